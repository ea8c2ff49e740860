"""File I/O: images (OpenImageIO), environment maps, meshes; tone mapping for LDR output.

The names below are imported on first use (PEP 562): reading an environment map does not load
the mesh readers (and with them the surface modules and scipy.spatial).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .._imaging import TONEMAPS, png_bytes, srgb_decode, srgb_encode, to_uint8, tonemap
    from .atomic import atomic_path
    from .envfiles import default_env_path, detect_layout, load_env, load_env_layout, save_env
    from .images import IMAGE_EXTENSIONS, read_image, read_layout, write_image
    from .meshes import read_mesh, read_obj, read_ply, write_mesh, write_obj, write_ply

#: Public name -> the module that defines it (relative to this package).
_LAZY = {
    **dict.fromkeys(
        ["TONEMAPS", "png_bytes", "srgb_decode", "srgb_encode", "to_uint8", "tonemap"],
        ".._imaging",
    ),
    "atomic_path": ".atomic",
    **dict.fromkeys(
        ["default_env_path", "detect_layout", "load_env", "load_env_layout", "save_env"],
        ".envfiles",
    ),
    **dict.fromkeys(["IMAGE_EXTENSIONS", "read_image", "read_layout", "write_image"], ".images"),
    **dict.fromkeys(
        ["read_mesh", "read_obj", "read_ply", "write_mesh", "write_obj", "write_ply"], ".meshes"
    ),
}

__all__ = [
    "IMAGE_EXTENSIONS",
    "TONEMAPS",
    "atomic_path",
    "default_env_path",
    "detect_layout",
    "load_env",
    "load_env_layout",
    "png_bytes",
    "read_image",
    "read_layout",
    "read_mesh",
    "read_obj",
    "read_ply",
    "save_env",
    "srgb_decode",
    "srgb_encode",
    "to_uint8",
    "tonemap",
    "write_image",
    "write_mesh",
    "write_obj",
    "write_ply",
]


def __getattr__(name: str) -> Any:
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(where, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
