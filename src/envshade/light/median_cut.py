"""Light extraction: Debevec's median cut, and shading with the extracted lights.

Debevec 2005, "A Median Cut Algorithm for Light Probe Sampling": the sphere, parametrised as a
lat-long rectangle, is cut recursively into regions of equal energy, each cut across the
region's longer side (its width measured as Delta-u 2 pi sin(theta_centre), its height as
Delta-v pi, so that the cut follows true angular extent). Here the energy of a texel is its
luminance times its solid angle (so any layout works, through ``env.directions()`` and
``env.solid_angles()``), cuts fall between texels of distinct coordinates where possible, and
each region becomes one light at its energy centroid with ``rgb = sum L dOmega`` over the
region: every texel is in exactly one region, so the lights' total equals ``env.power()``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_array, as_instance, as_int
from ..conventions import latlong_dir_to_uv, luminance
from ..envmap import EnvMap
from ..errors import EnvshadeError
from . import _budget

__all__ = ["Lights", "median_cut", "shade_lights"]


@dataclass(frozen=True)
class Lights:
    """Directional lights: unit ``directions`` (n, 3) toward the light, ``rgb`` (n, C) in
    radiance x sr (the integral of L over the light's region)."""

    directions: NDArray[np.float64]
    rgb: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.directions.shape[0])

    def to_json(self) -> dict[str, list[dict[str, list[float]]]]:
        """{"lights": [{"direction": [x, y, z], "rgb": [r, g, b]}, ...]}."""
        return {
            "lights": [
                {"direction": [float(v) for v in d], "rgb": [float(v) for v in c]}
                for d, c in zip(self.directions, self.rgb, strict=True)
            ]
        }


def _split(
    idx: NDArray[np.intp], u: NDArray, v: NDArray, e: NDArray
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    uu, vv = u[idx], v[idx]
    du = (uu.max() - uu.min()) * 2.0 * math.pi * math.sin(math.pi * 0.5 * (vv.max() + vv.min()))
    dv = (vv.max() - vv.min()) * math.pi
    coord = uu if du >= dv else vv
    order = np.argsort(coord, kind="stable")
    cs = np.cumsum(e[idx][order])
    total = cs[-1]
    k = int(np.searchsorted(cs, 0.5 * total)) if total > 0 else idx.size // 2
    k = min(max(k, 0), idx.size - 1)
    c_sorted = coord[order]
    # Cut between distinct coordinate values: before or after the run holding index k.
    lo = int(np.searchsorted(c_sorted, c_sorted[k], side="left"))
    hi = int(np.searchsorted(c_sorted, c_sorted[k], side="right"))
    cands = [c for c in (lo, hi) if 0 < c < idx.size]
    if cands:
        cut = min(cands, key=lambda c: abs(cs[c - 1] - 0.5 * total))
    else:  # every texel has the same coordinate: cut by rank
        cut = max(1, min(idx.size - 1, k + 1))
    return idx[order[:cut]], idx[order[cut:]]


def median_cut(env: EnvMap, n: int) -> Lights:
    """Extract ``n`` directional lights from ``env`` by median cut (see module docstring).

    While at least twice as many lights are still needed every region is cut (Debevec's
    levels); the last, partial level cuts the regions with the most energy first. Regions of a
    single texel are not cut, so fewer than n lights come back only for maps with fewer than
    n texels.
    """
    _budget.check_env(env)
    n = as_int("n", n, lo=1, hi=_budget.MAX_LIGHTS)
    d = env.directions().reshape(-1, 3)
    sa = env.solid_angles().reshape(-1)
    keep = sa > 0
    d = d[keep]
    w = env.data.reshape(-1, env.channels)[keep].astype(np.float64) * sa[keep, None]
    lum = luminance(w) if env.channels >= 3 else w.mean(axis=1)
    e = np.maximum(lum, 0.0)
    u, v = latlong_dir_to_uv(d)
    regions = [np.arange(d.shape[0])]
    while len(regions) < n:
        cuttable = [r for r in regions if r.size > 1]
        if not cuttable:
            break
        need = n - len(regions)
        if need < len(cuttable):
            cuttable.sort(key=lambda r: -float(e[r].sum()))
            cuttable = cuttable[:need]
        chosen = {id(r) for r in cuttable}
        nxt: list[NDArray[np.intp]] = []
        for r in regions:
            if id(r) in chosen:
                nxt.extend(_split(r, u, v, e))
            else:
                nxt.append(r)
        regions = nxt
    dirs = np.empty((len(regions), 3))
    rgb = np.empty((len(regions), env.channels))
    for i, r in enumerate(regions):
        er = e[r]
        c = (er[:, None] * d[r]).sum(axis=0) if er.sum() > 0 else d[r].sum(axis=0)
        norm = np.linalg.norm(c)
        dirs[i] = c / norm if norm > 0 else d[r][0]
        rgb[i] = w[r].sum(axis=0)
    return Lights(dirs, rgb)


def shade_lights(normals: ArrayLike, albedo: ArrayLike, lights: Lights) -> NDArray[np.float64]:
    """Lambertian shading by directional lights, the lecture's B = c sum_j max(0, d_j.n) i_j.

    normals (..., 3) unit; albedo scalar, (C,) or (..., C); returns (..., C) outgoing radiance
    albedo / pi * sum_j max(0, d_j . n) rgb_j, which matches the irradiance maps'
    ``scale="radiance"`` convention (albedo x lookup).
    """
    nr = as_array("normals", normals)
    if nr.ndim < 1 or nr.shape[-1] != 3:
        raise EnvshadeError(f"normals must have shape (..., 3), got {nr.shape}")
    as_instance("lights", lights, Lights, "from median_cut(env, n)")
    cos = np.maximum(nr @ lights.directions.T, 0.0)
    return np.asarray(albedo, dtype=np.float64) / math.pi * (cos @ lights.rgb)
