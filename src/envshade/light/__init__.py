"""Environment light: spherical harmonics, irradiance, specular prefilter, light extraction."""

from .bake import Bake, BakeOptions, bake
from .irradiance import (
    direct_irradiance,
    irradiance_at,
    irradiance_error,
    irradiance_map,
    relative_error,
)
from .median_cut import Lights, median_cut, shade_lights
from .sh import (
    sh_band_factors,
    sh_basis,
    sh_eval,
    sh_irradiance,
    sh_project,
    sh_rotate,
    sh_rotation_matrices,
    sh_window,
)
from .specular import brdf_lut, cube_to_latlong, ggx_reference, prefilter_specular

__all__ = [
    "Bake",
    "BakeOptions",
    "Lights",
    "bake",
    "brdf_lut",
    "cube_to_latlong",
    "direct_irradiance",
    "ggx_reference",
    "irradiance_at",
    "irradiance_error",
    "irradiance_map",
    "median_cut",
    "prefilter_specular",
    "relative_error",
    "sh_band_factors",
    "sh_basis",
    "sh_eval",
    "sh_irradiance",
    "sh_project",
    "sh_rotate",
    "sh_rotation_matrices",
    "sh_window",
    "shade_lights",
]
