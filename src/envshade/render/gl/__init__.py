"""OpenGL (moderngl, headless EGL) rendering; shaders live in ``shaders/*.glsl``."""

from ..shaders import toon_ramps
from .context import get_context, load_shader
from .gbuffer import GBuffer
from .passes import cube_face_view
from .renderer import SHADERS, Renderer

__all__ = [
    "GBuffer",
    "Renderer",
    "SHADERS",
    "cube_face_view",
    "get_context",
    "load_shader",
    "toon_ramps",
]
