"""File I/O: images (OpenImageIO), environment maps, meshes; tone mapping for LDR output."""

from .._imaging import TONEMAPS, png_bytes, srgb_decode, srgb_encode, to_uint8, tonemap
from .atomic import atomic_path
from .envfiles import default_env_path, detect_layout, load_env, load_env_layout, save_env
from .images import IMAGE_EXTENSIONS, read_image, write_image
from .meshes import read_mesh, read_obj, read_ply, write_mesh, write_obj, write_ply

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
