"""Embedded data: the Utah teapot patches and the default studio environment (CC0)."""
