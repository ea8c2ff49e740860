"""Environment maps: layouts, direction<->texel maps, solid angles, one sampler, one mip chain.

``layouts`` (geometry of every layout), ``mips`` (the mip / rip chain), ``plan`` (resampling
plans: the one sampler and resampler, and their cache), ``maps`` (the map containers,
conversion and rotation), ``cubelayouts`` (cube file arrangements), ``procedural``.
"""

from . import procedural, symmetry
from .cubelayouts import (
    CUBE_ARRANGEMENTS,
    cube_direction,
    cube_lookup,
    cube_solid_angles,
    cube_texel_directions,
    pack_cube,
    unpack_cube,
)
from .layouts import (
    ALL_LAYOUTS,
    CUBE_FILE_LAYOUTS,
    IMAGE_LAYOUTS,
    LAYOUTS,
    Layout,
    get_layout,
    latlong_solid_angles,
    latlong_texel_directions,
)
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
    clear_plan_cache,
    convert,
    default_size,
    make_env,
    rotate,
)
from .mips import Levels, mip_chain
from .plan import PLANS, Plan, PlanCache, rotation_matrix

__all__ = ["ALL_LAYOUTS", "CUBE_ARRANGEMENTS", "CUBE_FILE_LAYOUTS", "IMAGE_LAYOUTS", "LAYOUTS",
           "MAP_TYPES", "PLANS", "AngularMap", "CubeMap", "EnvMap", "LatLongMap", "Layout",
           "Levels", "MirrorBallMap", "OctahedralMap", "ParaboloidMap", "Plan", "PlanCache",
           "SphereMap", "clear_plan_cache", "convert", "cube_direction", "cube_lookup",
           "cube_solid_angles", "cube_texel_directions", "default_size", "get_layout",
           "latlong_solid_angles", "latlong_texel_directions", "make_env", "mip_chain", "pack_cube",
           "procedural", "rotate", "rotation_matrix", "symmetry",
           "unpack_cube"]  # fmt: skip
