"""envshade.cli."""
