"""envshade: environment maps, image-based lighting, shading and curved surfaces."""

from __future__ import annotations

__version__ = "0.1.0"

from . import render  # a callable module: envshade.render(mesh, ...) renders  # noqa: E402
from .errors import EnvshadeError
from .geom import Mesh, teapot, teapot_patches
from .io import load_env, read_image, read_mesh, save_env, write_image, write_mesh

__all__ = [
    "EnvshadeError",
    "Mesh",
    "__version__",
    "load_env",
    "read_image",
    "read_mesh",
    "render",
    "save_env",
    "teapot",
    "teapot_patches",
    "write_image",
    "write_mesh",
]
