"""Seamless sampling of any layout: bilinear taps through the layout's pad table, and mips.

Bilinear filtering reads the 2 x 2 texels around a point on its plane; a tap beyond a plane's
edge reads the texel the layout's pad table names (the adjacent cube face, the opposite
meridian across a lat-long pole, the mirrored octahedral border). At a cube corner, where only
three texels exist, the missing one is the average of the other three (as
GL_TEXTURE_CUBE_MAP_SEAMLESS specifies). Taps with no data (outside a probe's disc) are dropped
and the remaining weights renormalised, so the black surround of a photographed probe is never
blended in; a point whose four taps all lack data falls back to the nearest texel with data.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .layouts import CORNER, POLE_N, POLE_S, Layout, Shape

__all__ = ["bilinear_taps", "nearest_taps", "sample_flat", "mip_chain", "resolve_poles"]


def _tables(layout: Layout, shape: Shape) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    return layout.pad_table(shape), layout.nearest_valid(shape)


def nearest_taps(layout: Layout, shape: Shape, dirs: ArrayLike) -> NDArray[np.int64]:
    """Flat index of the texel containing each direction, (...) int64."""
    d = np.asarray(dirs, dtype=np.float64)
    P, H, W = shape
    p, x, y = layout.dir_to_texel(d, shape)
    i = np.clip(np.floor(x).astype(np.int64), 0, W - 1)
    j = np.clip(np.floor(y).astype(np.int64), 0, H - 1)
    return layout.nearest_valid(shape)[p, j + 1, i + 1]


def bilinear_taps(
    layout: Layout, shape: Shape, dirs: ArrayLike
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The four texels and weights of seamless bilinear filtering at each direction.

    dirs : (..., 3) float  ->  idx (..., 4) int64 flat texel indices, w (..., 4) float64
    weights summing to 1. Lat-long taps may be POLE_N / POLE_S: the mean of the first / last
    row (:func:`resolve_poles`); every other index is >= 0.
    """
    d = np.asarray(dirs, dtype=np.float64)
    P, H, W = shape
    p, x, y = layout.dir_to_texel(d, shape)
    return taps_at(layout, shape, p, x, y)


def taps_at(
    layout: Layout, shape: Shape, p: ArrayLike, x: ArrayLike, y: ArrayLike
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Bilinear taps at continuous texel coordinates (see :func:`bilinear_taps`)."""
    P, H, W = shape
    table, nearest = _tables(layout, shape)
    p = np.asarray(p, dtype=np.int64)
    xs = np.asarray(x, dtype=np.float64) - 0.5
    ys = np.asarray(y, dtype=np.float64) - 0.5
    x0 = np.clip(np.floor(xs), -1, W - 1)
    y0 = np.clip(np.floor(ys), -1, H - 1)
    fx = np.clip(xs - x0, 0.0, 1.0)
    fy = np.clip(ys - y0, 0.0, 1.0)
    if layout.name == "latlong":
        # Between the first row's centres and the pole (half a texel), interpolate linearly
        # towards the pole value; likewise at the bottom.
        fy = np.where(y0 < 0, 2.0 * fy - 1.0, np.where(y0 >= H - 1, 2.0 * fy, fy))
        fy = np.clip(fy, 0.0, 1.0)
    # One flat index into the padded table, then its four neighbours.
    base = (p * (H + 2) + (y0.astype(np.int64) + 1)) * (W + 2) + (x0.astype(np.int64) + 1)
    tf = table.reshape(-1)
    idx = np.empty(base.shape + (4,), np.int64)
    idx[..., 0] = tf.take(base)
    idx[..., 1] = tf.take(base + 1)
    idx[..., 2] = tf.take(base + (W + 2))
    idx[..., 3] = tf.take(base + (W + 3))
    gx, gy = 1.0 - fx, 1.0 - fy
    w = np.empty(base.shape + (4,), np.float64)
    w[..., 0] = gx * gy
    w[..., 1] = fx * gy
    w[..., 2] = gx * fy
    w[..., 3] = fx * fy
    corner = idx == CORNER if layout.planes > 1 else None
    if corner is not None and corner.any():
        # The missing corner texel is the mean of the other three.
        wc = np.where(corner, w, 0.0).sum(axis=-1, keepdims=True)
        w = np.where(corner, 0.0, w + wc / 3.0)
    missing = idx == -1 if layout.masked else None
    if missing is not None and missing.any():
        w = np.where(missing, 0.0, w)
        tot = w.sum(axis=-1, keepdims=True)
        empty = tot[..., 0] <= 1e-12
        w = w / np.where(tot > 1e-12, tot, 1.0)
        if empty.any():
            xc = np.clip(np.floor(np.asarray(x, float)).astype(np.int64), 0, W - 1) + 1
            yc = np.clip(np.floor(np.asarray(y, float)).astype(np.int64), 0, H - 1) + 1
            near = nearest[p, yc, xc]
            w[..., 0] = np.where(empty, 1.0, w[..., 0])
            idx[..., 0] = np.where(empty, near, idx[..., 0])
        idx = np.where(missing, 0, idx)
    return idx, w


def sample_flat(
    layout: Layout,
    shape: Shape,
    flat: NDArray[np.floating],
    dirs: ArrayLike,
    filter: str = "bilinear",
) -> NDArray[np.float32]:
    """Sample texels ``flat`` (P*H*W, C) of a layout in directions (..., 3) -> (..., C)."""
    if filter == "nearest":
        return np.asarray(flat[nearest_taps(layout, shape, dirs)], dtype=np.float32)
    if filter != "bilinear":
        raise ValueError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
    idx, w = bilinear_taps(layout, shape, dirs)
    flat = resolve_poles(layout, shape, flat)
    idx = np.where(idx == POLE_N, len(flat) - 2, np.where(idx == POLE_S, len(flat) - 1, idx))
    wf = w.astype(np.float32)
    out = flat[idx[..., 0]] * wf[..., 0, None]
    for k in range(1, 4):
        out += flat[idx[..., k]] * wf[..., k, None]
    return out.astype(np.float32, copy=False)


def resolve_poles(layout: Layout, shape: Shape, flat: NDArray[np.floating]) -> NDArray:
    """For lat-long, ``flat`` with the two pole values (row means) appended; else ``flat``."""
    if layout.name != "latlong":
        return flat
    _, H, W = shape
    f = np.asarray(flat)
    poles = np.stack([f[:W].mean(axis=0), f[(H - 1) * W : H * W].mean(axis=0)])
    return np.concatenate([f, poles.astype(f.dtype)])


def mip_chain(
    layout: Layout,
    shape: Shape,
    planes: NDArray[np.floating],
    min_size: int = 1,
    max_levels: int | None = None,
) -> list[NDArray[np.float32]]:
    """Mip levels of (P, H, W, C) texels by 2 x 2 solid-angle-weighted box filtering.

    Level k+1 texel = sum(omega L) / sum(omega) over its four children at level k. For the
    lat-long and cube layouts the children partition the parent exactly, so every level keeps
    the total power sum(omega L) of level 0 up to float rounding. Stops when a side is odd or
    would drop below ``min_size``, or after ``max_levels`` halvings. Returns the list
    starting with level 0.
    """
    out = [np.asarray(planes, dtype=np.float32)]
    cur = out[0]
    curw = layout.solid_angles(shape)
    P, H, W = shape
    while H % 2 == 0 and W % 2 == 0 and min(H, W) // 2 >= max(1, min_size):
        if max_levels is not None and len(out) > max_levels:
            break
        c = cur.shape[-1]
        wl = curw.reshape(P, H // 2, 2, W // 2, 2)
        num = (cur.astype(np.float64) * curw[..., None]).reshape(P, H // 2, 2, W // 2, 2, c)
        ws = wl.sum(axis=(2, 4))
        nxt = num.sum(axis=(2, 4)) / np.where(ws > 0, ws, 1.0)[..., None]
        H, W = H // 2, W // 2
        cur = nxt.astype(np.float32)
        curw = ws
        out.append(cur)
    return out
