"""Test helpers: an exact-quadrature sphere layout and small maps."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from envshade.envmap import EnvMap, LatLongMap


@lru_cache(maxsize=8)
def _gauss(h: int, w: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    z, wz = np.polynomial.legendre.leggauss(h)
    phi = 2.0 * np.pi * (np.arange(w) + 0.5) / w
    r = np.sqrt(1.0 - z * z)
    d = np.stack(
        [r[:, None] * np.cos(phi)[None], r[:, None] * np.sin(phi)[None], z[:, None] + 0 * phi], -1
    )
    sa = wz[:, None] * (2.0 * np.pi / w) * np.ones((1, w))
    return d, sa


@dataclass(frozen=True, eq=False)
class GaussMap(EnvMap):
    """Gauss-Legendre nodes in z (world +Z polar axis) x uniform azimuths: a layout whose
    texel sum integrates every polynomial of degree < min(2 H, W) on the sphere exactly."""

    layout = "gauss"

    def directions(self) -> NDArray[np.float64]:
        h, w = self.data.shape[:2]
        return _gauss(h, w)[0]

    def solid_angles(self) -> NDArray[np.float64]:
        h, w = self.data.shape[:2]
        return _gauss(h, w)[1]

    def sample(self, dirs: ArrayLike, filter: str = "bilinear") -> NDArray[np.float32]:
        raise NotImplementedError


def gauss_map(fn, h: int = 24, w: int = 48) -> GaussMap:  # type: ignore[no-untyped-def]
    """A GaussMap whose texels hold fn(directions (h, w, 3)) -> (h, w, C)."""
    d, _ = _gauss(h, w)
    v = np.asarray(fn(d), dtype=np.float32)
    return GaussMap(v if v.ndim == 3 else v[..., None])


def downsample(env: LatLongMap, factor: int) -> LatLongMap:
    """Box-downsample a lat-long by an integer factor (solid-angle weighted per row block)."""
    h, w, c = env.data.shape
    sa = env.solid_angles()
    num = (env.data * sa[..., None]).reshape(h // factor, factor, w // factor, factor, c)
    den = sa.reshape(h // factor, factor, w // factor, factor)
    return LatLongMap((num.sum((1, 3)) / den.sum((1, 3))[..., None]).astype(np.float32))


def panorama_names(paths: list[Path]) -> list[str]:
    return [p.stem for p in paths]
