"""Lat-long (equirectangular) direction <-> texel maps and sampling."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..conventions import latlong_dir_to_uv, latlong_uv_to_dir

__all__ = ["latlong_texel_directions", "latlong_solid_angles", "sample_latlong"]


def latlong_texel_directions(height: int, width: int | None = None) -> NDArray[np.float64]:
    """Unit directions of the texel centres of a lat-long map: (H, W, 3)."""
    width = 2 * height if width is None else width
    u = (np.arange(width) + 0.5) / width
    v = (np.arange(height) + 0.5) / height
    return latlong_uv_to_dir(u[None, :], v[:, None])


def latlong_solid_angles(height: int, width: int | None = None) -> NDArray[np.float64]:
    """Exact solid angle of every texel, (H, W): (2 pi / W) (cos theta_top - cos theta_bottom)."""
    width = 2 * height if width is None else width
    ct = np.cos(np.pi * np.arange(height + 1) / height)
    row = (2.0 * np.pi / width) * (ct[:-1] - ct[1:])
    return np.repeat(row[:, None], width, axis=1)


def sample_latlong(
    image: NDArray[np.floating], dirs: ArrayLike, filter: str = "bilinear"
) -> NDArray[np.float32]:
    """Sample an (H, W, C) lat-long image in directions (..., 3) -> (..., C).

    ``bilinear`` wraps in u and, across a pole, continues on the opposite meridian, so the
    result is continuous everywhere; ``nearest`` picks the texel containing the direction.
    """
    img = np.asarray(image)
    h, w = img.shape[:2]
    u, v = latlong_dir_to_uv(dirs)
    if filter == "nearest":
        i = np.minimum((u * w).astype(np.intp), w - 1)
        j = np.minimum((v * h).astype(np.intp), h - 1)
        return img[j, i].astype(np.float32)
    if filter != "bilinear":
        raise ValueError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
    x = u * w - 0.5
    y = v * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x0i = x0.astype(np.intp)
    y0i = y0.astype(np.intp)

    def fetch(jj: NDArray[np.intp], ii: NDArray[np.intp]) -> NDArray[np.floating]:
        # Rows above the top (or below the bottom) reflect across the pole, half a turn away.
        over = (jj < 0) | (jj >= h)
        jj = np.where(jj < 0, -jj - 1, np.where(jj >= h, 2 * h - jj - 1, jj))
        ii = np.where(over, ii + w // 2, ii) % w
        return img[jj, ii]

    top = fetch(y0i, x0i) * (1 - fx) + fetch(y0i, x0i + 1) * fx
    bot = fetch(y0i + 1, x0i) * (1 - fx) + fetch(y0i + 1, x0i + 1) * fx
    return (top * (1 - fy) + bot * fy).astype(np.float32)
