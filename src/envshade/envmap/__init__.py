"""Environment maps: layouts, direction<->texel maps, solid angles, sampling, conversion."""

from . import procedural
from .convert import convert, default_size, rotate, rotation_matrix
from .cube import cube_direction, cube_lookup, cube_solid_angles, cube_texel_directions
from .cubelayouts import (
    CUBE_ARRANGEMENTS,
    arrangement_lookup,
    arrangement_solid_angles,
    arrangement_texel_directions,
    pack_cube,
    unpack_cube,
)
from .latlong import latlong_solid_angles, latlong_texel_directions, sample_latlong
from .layouts import ALL_LAYOUTS, CUBE_FILE_LAYOUTS, IMAGE_LAYOUTS, LAYOUTS, Layout, get_layout
from .maps import (
    MAP_TYPES,
    AngularMap,
    CubeMap,
    EnvMap,
    LatLongMap,
    MirrorBallMap,
    OctahedralMap,
    ParaboloidMap,
    SphereMap,
    make_env,
)

__all__ = [
    "ALL_LAYOUTS",
    "CUBE_ARRANGEMENTS",
    "CUBE_FILE_LAYOUTS",
    "IMAGE_LAYOUTS",
    "LAYOUTS",
    "MAP_TYPES",
    "AngularMap",
    "CubeMap",
    "EnvMap",
    "LatLongMap",
    "Layout",
    "MirrorBallMap",
    "OctahedralMap",
    "ParaboloidMap",
    "SphereMap",
    "arrangement_lookup",
    "arrangement_solid_angles",
    "arrangement_texel_directions",
    "convert",
    "cube_direction",
    "cube_lookup",
    "cube_solid_angles",
    "cube_texel_directions",
    "default_size",
    "get_layout",
    "latlong_solid_angles",
    "latlong_texel_directions",
    "make_env",
    "pack_cube",
    "procedural",
    "rotate",
    "rotation_matrix",
    "sample_latlong",
    "unpack_cube",
]
