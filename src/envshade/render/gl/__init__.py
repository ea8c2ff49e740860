"""OpenGL (moderngl, headless EGL) rendering; shaders live in ``shaders/*.glsl``."""

from .context import get_context, load_shader
from .renderer import SHADERS, Renderer

__all__ = ["Renderer", "SHADERS", "get_context", "load_shader"]
