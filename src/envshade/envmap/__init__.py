"""Environment maps: layouts, direction <-> texel maps, solid angles, sampling, conversion."""

from .cube import cube_direction, cube_lookup, cube_solid_angles, cube_texel_directions
from .latlong import latlong_solid_angles, latlong_texel_directions, sample_latlong
from .maps import CubeMap, EnvMap, LatLongMap

__all__ = [
    "CubeMap",
    "EnvMap",
    "LatLongMap",
    "cube_direction",
    "cube_lookup",
    "cube_solid_angles",
    "cube_texel_directions",
    "latlong_solid_angles",
    "latlong_texel_directions",
    "sample_latlong",
]
