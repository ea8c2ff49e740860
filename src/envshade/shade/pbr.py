"""Image-based GGX shading with the split-sum approximation: twin of ``pbr.frag``.

Karis 2013, "Real Shading in Unreal Engine 4": the specular integral is split into a
prefiltered environment (one cube per roughness level, linearly spaced in roughness from 0 to
1) times a 2-D BRDF table (scale A, bias B) indexed by (n . v, roughness). The diffuse part
is Lambert from the irradiance cube. Fresnel uses Schlick with the roughness-aware bound of
Lagarde (F0 + (max(1 - roughness, F0) - F0)(1 - n . v)^5).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._util import as_lookup, dot, normalize
from .reflect import reflect

__all__ = ["sample_mips", "sample_lut", "pbr_split_sum"]


def sample_mips(levels: Sequence[Any], dirs: ArrayLike, lod: float) -> NDArray[np.float64]:
    """Radiance from a list of prefiltered maps at fractional level ``lod`` (linear blend).

    levels : EnvMaps or callables, level k for roughness k / (len - 1); dirs (..., 3).
    """
    top = len(levels) - 1
    lod = float(np.clip(lod, 0.0, top))
    l0 = int(np.floor(lod))
    l1 = min(l0 + 1, top)
    f = lod - l0
    a = as_lookup(levels[l0])(np.asarray(dirs, np.float64))
    if f == 0.0 or l1 == l0:
        return np.asarray(a, np.float64)
    b = as_lookup(levels[l1])(np.asarray(dirs, np.float64))
    return (1.0 - f) * np.asarray(a, np.float64) + f * np.asarray(b, np.float64)


def sample_lut(lut: ArrayLike, x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    """Bilinear lookup (clamp to edge, texel centres at +0.5) of an (H, W, C) table.

    x in [0, 1] runs along columns (n . v), y along rows (roughness): (...) -> (..., C).
    """
    t = np.asarray(lut, np.float64)
    h, w = t.shape[:2]
    u = np.clip(np.asarray(x, np.float64), 0.0, 1.0) * w - 0.5
    v = np.clip(np.asarray(y, np.float64), 0.0, 1.0) * h - 0.5
    i0 = np.floor(u)
    j0 = np.floor(v)
    fu = (u - i0)[..., None]
    fv = (v - j0)[..., None]
    i0 = i0.astype(np.intp)
    j0 = j0.astype(np.intp)
    i1 = np.clip(i0 + 1, 0, w - 1)
    j1 = np.clip(j0 + 1, 0, h - 1)
    i0 = np.clip(i0, 0, w - 1)
    j0 = np.clip(j0, 0, h - 1)
    top = t[j0, i0] * (1 - fu) + t[j0, i1] * fu
    bot = t[j1, i0] * (1 - fu) + t[j1, i1] * fu
    return top * (1 - fv) + bot * fv


def pbr_split_sum(
    normals: ArrayLike,
    view_dirs: ArrayLike,
    irradiance: Any,
    specular_levels: Sequence[Any],
    lut: ArrayLike,
    albedo: ArrayLike = (0.9, 0.6, 0.3),
    roughness: float = 0.3,
    metalness: float = 1.0,
) -> NDArray[np.float64]:
    """Outgoing radiance (..., 3) of a GGX surface under prefiltered environment light.

    irradiance : irradiance map E (CubeMap or callable); specular_levels : prefiltered
    radiance per roughness level; lut : (H, W, 2) split-sum table (A, B), columns n . v and
    rows roughness. albedo is the base colour, metalness in [0, 1].
    """
    n = normalize(normals)
    v = normalize(view_dirs)
    base = np.asarray(albedo, np.float64)
    nv = np.maximum(dot(n, v), 1e-4)
    r = reflect(-v, n)
    f0 = 0.04 * (1.0 - metalness) + base * metalness
    fr = f0 + (np.maximum(1.0 - roughness, f0) - f0) * ((1.0 - nv) ** 5)[..., None]
    kd = (1.0 - fr) * (1.0 - metalness)
    diffuse = kd * base / np.pi * as_lookup(irradiance)(n)
    lod = roughness * (len(specular_levels) - 1)
    pre = sample_mips(specular_levels, r, lod)
    ab = sample_lut(lut, nv, np.full(nv.shape, roughness))
    return diffuse + pre * (fr * ab[..., :1] + ab[..., 1:2])
