"""OpenGL (moderngl, headless EGL) rendering; shaders live in ``shaders/*.glsl``."""

from .context import get_context, load_shader
from .renderer import SHADERS, GBuffer, Renderer, cube_face_view, toon_ramps

__all__ = [
    "GBuffer",
    "Renderer",
    "SHADERS",
    "cube_face_view",
    "get_context",
    "load_shader",
    "toon_ramps",
]
