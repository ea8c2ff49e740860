"""CPU-side inputs of the environment shaders: cube, irradiance, SH, lights, prefilter, LUT.

Thin adapters over :mod:`envshade.light` (the computations live there).

Each function turns an EnvMap into the plain arrays the GLSL programs take (cube arrays
(6, N, N, 3), 9 SH irradiance coefficients (9, 3), lights (k, 3) + (k, 3), a list of
prefiltered cubes, a (H, W, 2) split-sum table). Results are cached per environment object
(weakly, shared by every Renderer), so a second renderer or a turntable pays nothing.
"""

from __future__ import annotations

import functools
import weakref
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from ..envmap import CubeMap, EnvMap

F = TypeVar("F", bound=Callable[..., Any])
_CACHE: weakref.WeakKeyDictionary[EnvMap, dict[tuple[Any, ...], Any]] = weakref.WeakKeyDictionary()


def _per_env(fn: F) -> F:
    """Cache ``fn(env, *args)`` per environment object and arguments."""

    @functools.wraps(fn)
    def wrapper(env: EnvMap, *args: Any) -> Any:
        slot = _CACHE.setdefault(env, {})
        key = (fn.__name__, *args)
        if key not in slot:
            slot[key] = fn(env, *args)
        return slot[key]

    return wrapper  # type: ignore[return-value]


__all__ = [
    "env_cube",
    "sh9_irradiance",
    "irradiance_cube",
    "directional_lights",
    "specular_levels",
    "split_sum_lut",
    "brightest_direction",
]


def env_cube(env: EnvMap, size: int | None = None) -> CubeMap:
    """The environment as a cube of ``size`` (default: a power of two near width / 4)."""
    if isinstance(env, CubeMap) and (size is None or size == env.size):
        return env
    if size is None:
        w = env.data.shape[1]
        size = int(max(16, min(1024, 2 ** round(np.log2(max(w, 4) / 4)))))
    return _to_cube(env, int(size))


@_per_env
def _to_cube(env: EnvMap, size: int) -> CubeMap:
    return env.to_cube(size)


@_per_env
def sh9_irradiance(env: EnvMap) -> NDArray[np.float64]:
    """Irradiance SH coefficients E_lm = A_l L_lm, (9, 3) (:func:`envshade.light.sh_project`)."""
    from ..light import sh_band_factors, sh_project

    coeffs = np.asarray(sh_project(env, 2), np.float64)[:, :3]
    a = sh_band_factors(2)
    band = np.array([a[0]] + [a[1]] * 3 + [a[2]] * 5)
    return coeffs * band[:, None]


@_per_env
def irradiance_cube(env: EnvMap, size: int = 32) -> CubeMap:
    """Irradiance E(n) on a cube of ``size`` (the lecture's "second environment map").

    :func:`envshade.light.irradiance_map` with its default ``fast`` method (under 1 % from
    brute force on the shared panoramas), stored as E (the shader multiplies albedo / pi).
    """
    from ..light import irradiance_map

    m = irradiance_map(env, size, layout="cube", scale="irradiance")
    assert isinstance(m, CubeMap)
    return CubeMap(np.ascontiguousarray(m.data[..., :3]))


@_per_env
def directional_lights(
    env: EnvMap, count: int = 16
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Median-cut lights (Debevec 2005, :func:`envshade.light.median_cut`).

    Returns unit directions (k, 3) toward the lights and intensities (k, 3) = sum L dω of each
    region, so sum_j i_j max(0, d_j . n) approximates E(n).
    """
    from ..light import median_cut

    lights = median_cut(env, int(count))
    return np.asarray(lights.directions, np.float64), np.asarray(lights.rgb, np.float64)[:, :3]


@_per_env
def specular_levels(env: EnvMap, levels: int = 6, size: int = 128) -> list[CubeMap]:
    """GGX-prefiltered cubes for roughness k / (levels - 1), faces size >> k
    (:func:`envshade.light.prefilter_specular`, Karis 2013 with n = v = r)."""
    from ..light import prefilter_specular

    return prefilter_specular(env, size, levels, "ggx")


@functools.lru_cache(maxsize=4)
def split_sum_lut(size: int = 64, samples: int = 512) -> NDArray[np.float32]:
    """Split-sum BRDF table (Karis 2013, :func:`envshade.light.brdf_lut`): (size, size, 2).

    Columns: n . v at texel centres; rows: roughness; channels: scale A and bias B.
    """
    from ..light import brdf_lut

    return np.asarray(brdf_lut(size, samples), np.float32)


@_per_env
def brightest_direction(env: EnvMap) -> NDArray[np.float64]:
    """Unit direction of the brightest spot of the map averaged to an 8 x 8 cube (the one
    method, :meth:`envshade.envmap.EnvMap.brightest_direction`, on a map too coarse for one hot
    texel to decide it)."""
    return env_cube(env, 8).brightest_direction()
