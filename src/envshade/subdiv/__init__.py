"""Subdivision surfaces: topology, Catmull-Clark, Loop, creases, limit evaluation."""
