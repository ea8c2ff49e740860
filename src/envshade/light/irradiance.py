"""Diffuse irradiance: E(n) = integral of max(0, d.n) L(d) dOmega over the sphere.

Three methods, all through the :class:`~envshade.envmap.EnvMap` interface (any layout):

``brute``
    The sum over every input texel, max(0, d.n) L(d) dOmega(d) (texel centres, exact solid
    angles), as a blocked matrix product. Source texels are grouped into tiles of about 1024
    (the cells of a coarse cube); for each (normal, tile) pair the cone bounding the tile's
    directions decides whether every d.n is >= 0 (then the tile's sum is exactly
    n . sum(d w), its first moment, summed for all such tiles in one matrix product), every
    d.n <= 0 (then it is 0), or the tile straddles the horizon of n, in which case the clamped
    product max(0, N D^T) W is formed explicitly in float32 blocks of at most 2^22 elements
    (16 MiB), accumulated in float64. The moment shortcut is the same sum, reordered.
    Memory: float64 and float32 copies of the texel directions and weights (about 200 bytes
    per RGB texel in all), per chunk of 4096 normals a float32 (4096 x tiles) classification
    (tiles = texels / 1024: 8 MiB for a 2048 x 1024 source), and the 16 MiB block.

``sh``
    The order-2 projection (9 coefficients) and the band factors A0 = pi, A1 = 2 pi / 3,
    A2 = pi / 4 (Ramamoorthi & Hanrahan 2001).

``fast`` (default)
    Brute force over an energy-preserving reduction of the source. The texels are gathered
    into the cells of a 32 x 32-per-face cube (6144 cells, about 2.8 degrees wide), each cell
    keeping its exact per-channel first moment M_c = sum d w_c (for a lat-long this is done
    without per-texel directions: the moments of b x b texel blocks are separable sums, and
    the blocks go to the cell holding their centroid). A cell counts for normal n when its
    solid-angle centroid is above the horizon of n, and then contributes n . M_c: exact for
    every cell entirely above the horizon (the clamped cosine is linear there) or entirely
    below it; a cell cut by the horizon errs by at most sin(cell radius) times its power.
    The 1024 brightest texels (largest luminance x solid angle: the sun, lamps) are taken out
    of their cells and summed exactly. Cost: one (normals x cells) sign matrix and one
    (normals x cells) x (cells x 3 C) product, independent of the source size after the
    reduction. Measured against brute force on the six shared panoramas (32^2 cube,
    per-normal max-over-channels relative error): mean <= 0.04 %, max <= 2.1 % (night; studio
    0.8 %); numbers per map in ``bench/README.md``.

Both sums are normalised by the same sum taken for a constant map, pi / sum max(0, d.n)
dOmega: the quadrature's own value of the cosine integral, within 2e-6 of pi at 1024 x 512
(7e-4 at 64 x 32). A constant environment L therefore gives exactly pi L at every normal for
every method (white furnace), and the brute-force map still matches the plain sum
(:func:`direct_irradiance`) to the quadrature error.

Maps store E(n)/pi by default (``scale="radiance"``: the radiance leaving a white Lambertian
surface, so shading is albedo x lookup) or E(n) (``scale="irradiance"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_array, as_choice
from ..conventions import luminance
from ..envmap import IMAGE_LAYOUTS, CubeMap, EnvMap, LatLongMap, cube_lookup
from ..errors import EnvshadeError
from . import _budget
from ._blas import single_blas
from .sh import sh_irradiance, sh_project

__all__ = [
    "METHODS",
    "SCALES",
    "irradiance_at",
    "irradiance_map",
    "irradiance_error",
    "direct_irradiance",
    "relative_error",
]

METHODS = ("fast", "sh", "brute")
SCALES = ("radiance", "irradiance")

_TILE = 1024  # source texels per tile (brute)
_BLOCK = 1 << 22  # elements of one explicit (normals x texels) float32 block: 16 MiB
_NORMALS = 4096  # normals classified at a time (brute): a float32 (4096 x tiles) matrix
_FAST_CELLS = 32  # cells per cube-face edge (fast)
_FAST_BRIGHT = 1024  # texels summed exactly (fast)

Progress = Callable[[int, int], None]
_LAYOUTS = IMAGE_LAYOUTS


def _texels(
    env: EnvMap,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Directions (T, 3), weights L dOmega (T, C) and solid angles (T,) of the texels with
    non-zero solid angle."""
    d = env.directions().reshape(-1, 3)
    sa = env.solid_angles().reshape(-1)
    w = env.data.reshape(-1, env.channels).astype(np.float64) * sa[:, None]
    keep = sa > 0
    if not keep.all():
        d, w, sa = d[keep], w[keep], sa[keep]
    return d, w, sa


def _cell_ids(d: NDArray[np.float64], g: int) -> NDArray[np.intp]:
    face, s, t = cube_lookup(d)
    i = np.minimum((s * g).astype(np.intp), g - 1)
    j = np.minimum((t * g).astype(np.intp), g - 1)
    return (face * g + j) * g + i


class _Cells:
    """Texels grouped by the cells of a g x g-per-face cube: sorted order, offsets and cones."""

    def __init__(self, d: NDArray[np.float64], w: NDArray[np.float64], target: int) -> None:
        g = max(1, int(round(math.sqrt(d.shape[0] / (6.0 * target)))))
        ids = _cell_ids(d, g)
        order = np.argsort(ids, kind="stable")
        counts = np.bincount(ids, minlength=6 * g * g)
        nz = counts > 0
        self.counts = counts[nz]
        self.offsets = np.concatenate([[0], np.cumsum(self.counts)[:-1]])
        self.d = d[order]
        self.w = w[order]
        sid = np.repeat(np.arange(self.counts.size), self.counts)
        axis = np.stack([np.bincount(sid, weights=self.d[:, i]) for i in range(3)], axis=1)
        norm = np.linalg.norm(axis, axis=1, keepdims=True)
        self.axis = axis / np.where(norm > 0, norm, 1.0)
        cos = np.einsum("ti,ti->t", self.d, self.axis[sid])
        cosmin = np.minimum.reduceat(cos, self.offsets)
        self.half = np.where(norm[:, 0] > 0, np.arccos(np.clip(cosmin, -1.0, 1.0)), np.pi)
        c = w.shape[1]
        self.moment = np.stack(
            [
                np.bincount(sid, weights=self.d[:, i] * self.w[:, ch], minlength=self.counts.size)
                for i in range(3)
                for ch in range(c)
            ],
            axis=1,
        ).reshape(-1, 3, c)

    def __len__(self) -> int:
        return int(self.counts.size)


def _brute(
    d: NDArray[np.float64],
    w: NDArray[np.float64],
    normals: NDArray[np.float64],
    progress: Progress | None = None,
) -> NDArray[np.float64]:
    c = w.shape[1]
    nrm = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    n_out = nrm.shape[0]
    if n_out == 0 or d.shape[0] == 0:
        return np.zeros((n_out, c))
    cells = _Cells(d, w, _TILE)
    nt = len(cells)
    # Normal n and tile t (axis a, half-angle h): every d.n > 0 iff angle(n, a) + h < pi/2,
    # i.e. n.a > sin h; every d.n < 0 iff n.a < -sin h (a small margin keeps it safe).
    sinh = np.where(cells.half < 0.5 * np.pi, np.sin(np.minimum(cells.half, 0.5 * np.pi)), 2.0)
    sinh = (sinh + 1e-5).astype(np.float32)
    axis32 = cells.axis.T.astype(np.float32)
    mom32 = cells.moment.reshape(nt, 3 * c).astype(np.float32)
    d32 = cells.d.astype(np.float32)
    w32 = cells.w.astype(np.float32)
    n32 = nrm.astype(np.float32)
    out = np.zeros((n_out, c))
    chunks = range(0, n_out, _NORMALS)
    total = len(chunks) * nt
    step = max(1, total // 100)
    done = 0
    for a0 in chunks:
        nb = n32[a0 : a0 + _NORMALS]
        cosb = nb @ axis32  # (normals, tiles)
        pos = cosb > sinh
        mid = np.ascontiguousarray((~pos & (cosb >= -sinh)).T)  # (tiles, normals)
        mom = (pos.astype(np.float32) @ mom32).astype(np.float64).reshape(-1, 3, c)
        out[a0 : a0 + _NORMALS] = np.einsum("ni,nic->nc", nrm[a0 : a0 + _NORMALS], mom)
        for t in range(nt):
            sel = np.flatnonzero(mid[t])
            if sel.size:
                a = int(cells.offsets[t])
                cnt = int(cells.counts[t])
                b = slice(a, a + cnt)
                per = max(1, _BLOCK // cnt)
                for k in range(0, sel.size, per):
                    sk = sel[k : k + per]
                    gm = nb[sk] @ d32[b].T
                    np.maximum(gm, 0.0, out=gm)
                    out[a0 + sk] += gm @ w32[b]
            done += 1
            if progress is not None and (done % step == 0 or done == total):
                progress(done, total)
    return out


def _fast_reduce_generic(
    env: EnvMap,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Cell moments (3, C+1, cells) and the bright texels' directions (K, 3) and weights
    (K, C+1), for any layout (the last weight channel is the solid angle)."""
    d, w, sa = _texels(env)
    wa = np.concatenate([w, sa[:, None]], axis=1)
    c = wa.shape[1]
    g = _FAST_CELLS
    ncell = 6 * g * g
    k = min(_FAST_BRIGHT, d.shape[0])
    lum = np.abs(luminance(w))
    bright = np.argpartition(lum, -k)[-k:] if k < d.shape[0] else np.arange(d.shape[0])
    wb = wa[bright]
    wa[bright] = 0.0
    cell = _cell_ids(d, g)
    mom = np.empty((3, c, ncell))
    for i in range(3):
        for ch in range(c):
            mom[i, ch] = np.bincount(cell, weights=d[:, i] * wa[:, ch], minlength=ncell)
    return mom, d[bright], wb


def _fast_reduce_latlong(
    env: LatLongMap,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Same as the generic reduction for a lat-long, without per-texel directions: the first
    moments of b x b texel blocks are separable sums (rows share theta, columns share phi),
    and the blocks are then binned into the cube cells by their centroids."""
    data = env.data
    h, w, c0 = data.shape
    b = 1
    while h % (2 * b) == 0 and w % (2 * b) == 0 and 2 * b <= w // 128:
        b *= 2
    theta = np.pi * (np.arange(h) + 0.5) / h
    phi = 2.0 * np.pi * (np.arange(w) + 0.5) / w
    ct = np.cos(np.pi * np.arange(h + 1) / h)
    sa_row = (2.0 * np.pi / w) * (ct[:-1] - ct[1:])
    c = c0 + 1
    # Bright texels (luminance x solid angle), taken out and summed exactly.
    lum = np.abs(luminance(data))
    lum *= sa_row[:, None].astype(np.float32)
    k = min(_FAST_BRIGHT, h * w)
    flat = np.argpartition(lum.reshape(-1), -k)[-k:]
    bj, bi = np.divmod(flat, w)
    st, ctt = np.sin(theta[bj]), np.cos(theta[bj])
    bd = np.stack([-np.sin(phi[bi]) * st, ctt, np.cos(phi[bi]) * st], axis=1)
    bw = np.concatenate([data[bj, bi], np.ones((k, 1), np.float32)], axis=1).astype(np.float64)
    bw *= sa_row[bj, None]
    # Column sums within blocks, weighted by 1, sin(phi), cos(phi): one pass over the data.
    trig = np.stack([np.ones(w), np.sin(phi), np.cos(phi)], axis=-1).reshape(w // b, b, 3)
    lb = data.reshape(h, w // b, b, c0).transpose(1, 0, 3, 2)  # (I, j, c, k) view
    f = np.matmul(lb, trig.astype(np.float32)[:, None, :, :]).transpose(1, 0, 2, 3)
    fo = np.broadcast_to(trig.sum(axis=1)[None, :, None, :], (h, w // b, 1, 3))
    f = np.concatenate([f.astype(np.float64), fo], axis=2)  # solid-angle channel: L = 1
    s0, ss, sc = f[..., 0], f[..., 1], f[..., 2]
    # Row sums within blocks with sin/cos(theta) x solid angle.
    ws = (np.sin(theta) * sa_row).reshape(h // b, b)
    wc = (np.cos(theta) * sa_row).reshape(h // b, b)

    def rows(a: NDArray, wt: NDArray) -> NDArray:
        return np.einsum("JkIc,Jk->JIc", a.reshape(h // b, b, w // b, c), wt)

    mx = -rows(ss, ws)
    my = rows(s0, wc)
    mz = rows(sc, ws)
    blk = np.stack([mx, my, mz], axis=0).reshape(3, -1, c)  # (3, blocks, C+1)
    cen = blk[:, :, -1].T  # solid-angle centroids (blocks, 3)
    g = _FAST_CELLS
    ncell = 6 * g * g
    cell = _cell_ids(cen, g)
    blk_of = (bj // b) * (w // b) + bi // b
    np.subtract.at(blk.transpose(1, 0, 2), blk_of, bd[:, :, None] * bw[:, None, :])
    mom = np.empty((3, c, ncell))
    for i in range(3):
        for ch in range(c):
            mom[i, ch] = np.bincount(cell, weights=blk[i, :, ch], minlength=ncell)
    return mom, bd, bw


def _fast(env: EnvMap, normals: NDArray[np.float64]) -> NDArray[np.float64]:
    nrm = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    if isinstance(env, LatLongMap):
        mom, bd, bw = _fast_reduce_latlong(env)
    else:
        mom, bd, bw = _fast_reduce_generic(env)
    c, ncell = mom.shape[1], mom.shape[2]
    n32 = nrm.astype(np.float32)
    # A cell counts where its solid-angle centroid is above the horizon: [n . M_omega > 0].
    # In chunks of 256 normals: the (normals x cells) matrices stay a few MiB.
    a32 = mom[:, -1, :].astype(np.float32)
    m32 = mom.transpose(2, 0, 1).reshape(ncell, 3 * c).astype(np.float32)
    acc = np.empty((nrm.shape[0], 3 * c))
    for a in range(0, nrm.shape[0], 256):
        side = (n32[a : a + 256] @ a32) > 0.0
        acc[a : a + 256] = side.astype(np.float32) @ m32
    e = np.einsum("ni,nic->nc", nrm, acc.reshape(-1, 3, c))
    cos = n32 @ bd.T.astype(np.float32)
    np.maximum(cos, 0.0, out=cos)
    e += cos @ bw.astype(np.float32)
    return e


def irradiance_at(
    env: EnvMap,
    normals: ArrayLike,
    method: str = "fast",
    progress: Progress | None = None,
) -> NDArray[np.float64]:
    """Irradiance E(n) (radiance x sr) at unit normals (..., 3) -> (..., C), float64.

    ``method`` is ``fast``, ``sh`` (order 2) or ``brute``; see the module docstring.
    ``progress(done, total)`` is called as the brute-force sum advances.
    """
    _budget.check_env(env)
    nr = as_array("normals", normals)
    if nr.ndim < 1 or nr.shape[-1] != 3:
        raise EnvshadeError(f"normals must have shape (..., 3), got {nr.shape}")
    _budget.check_memory(_budget.irradiance_bytes(env, nr.size // 3, method), "irradiance")
    shape = nr.shape[:-1]
    nr = nr.reshape(-1, 3)
    with single_blas():
        e = _irradiance(env, nr, method, progress)
    return e.reshape(shape + (env.channels,))


def _irradiance(
    env: EnvMap, nr: NDArray[np.float64], method: str, progress: Progress | None
) -> NDArray[np.float64]:
    if method == "sh":
        e = sh_irradiance(sh_project(env, 2), nr)
    elif method in ("brute", "fast"):
        # The solid angle rides along as an extra channel: its sum is the quadrature's own
        # value of the cosine integral (pi), by which the result is normalised.
        if method == "brute":
            d, w, sa = _texels(env)
            ea = _brute(d, np.concatenate([w, sa[:, None]], axis=1), nr, progress)
        else:
            ea = _fast(env, nr)
        k = ea[:, -1:]
        e = math.pi * ea[:, :-1] / np.where(k > 0, k, 1.0)
    else:
        raise ValueError(f"unknown irradiance method {method!r}: use one of {', '.join(METHODS)}")
    return e


def _out_map(size: int, layout: str) -> EnvMap:
    """An all-zero map of ``layout`` at ``size`` (the template whose normals are evaluated)."""
    if layout == "cube":
        return CubeMap(np.zeros((6, size, size, 1), np.float32))
    if layout == "latlong":
        return LatLongMap(np.zeros((size, 2 * size, 1), np.float32))
    from ..envmap.layouts import IMAGE_LAYOUTS
    from ..envmap.maps import convert

    if layout not in IMAGE_LAYOUTS:
        raise ValueError(
            f"unknown irradiance layout {layout!r}: use one of {', '.join(IMAGE_LAYOUTS)}"
        )
    return convert(CubeMap(np.zeros((6, 1, 1, 1), np.float32)), layout, size)


def irradiance_map(
    env: EnvMap,
    size: int = 32,
    method: str = "fast",
    layout: str = "cube",
    scale: str = "radiance",
    progress: Progress | None = None,
) -> EnvMap:
    """Diffuse irradiance environment map of ``env``.

    size : face edge of the cube (or height of the lat-long, width 2 size);
    layout : ``cube`` (6, size, size, C), ``latlong`` (size, 2 size, C) or any in-memory
    layout of :mod:`envshade.envmap.layouts` (mirrorball, angular, octahedral, ...; texels
    outside a probe's disc are 0);
    scale : ``radiance`` stores E(n)/pi (albedo x lookup shades a Lambertian surface),
    ``irradiance`` stores E(n). A constant environment L gives L (resp. pi L) everywhere.
    """
    _budget.check_env(env)
    as_choice("scale", scale, SCALES)
    size = _budget.check_irradiance(env, size, method, as_choice("layout", layout, _LAYOUTS))
    tmpl = _out_map(size, layout)
    e = irradiance_at(env, tmpl.directions(), method, progress)
    if scale == "radiance":
        e = e / math.pi
    if layout not in ("cube", "latlong"):
        e = np.where(tmpl.valid()[..., None], e, 0.0)  # outside a probe's disc
    return tmpl.with_data(e.astype(np.float32))


def relative_error(approx: ArrayLike, ref: ArrayLike) -> NDArray[np.float64]:
    """Per-normal relative error: max over channels of |approx - ref| / |ref|, (..., C) -> (...).

    Channels whose reference is exactly 0 count as 0 error if approx is 0 too, else inf.
    """
    a = np.asarray(approx, dtype=np.float64)
    r = np.asarray(ref, dtype=np.float64)
    diff = np.abs(a - r)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(diff == 0, 0.0, diff / np.abs(r))
    return rel.max(axis=-1)


def irradiance_error(
    env: EnvMap, method: str = "fast", size: int = 32, reference: CubeMap | None = None
) -> dict[str, float]:
    """Mean and max per-normal relative error of ``method`` against brute force.

    Evaluated at the texel centres of a ``size``^2 cube; the error of a normal is the largest
    of its per-channel relative errors (:func:`relative_error`). ``reference``: a brute-force
    cube of that size with the default scale (E/pi), to avoid recomputing it.
    Returns {"mean": ..., "max": ...} as fractions.
    """
    ref = reference if reference is not None else irradiance_map(env, size, "brute")
    if not isinstance(ref, CubeMap):
        raise ValueError("reference must be a cube irradiance map")
    approx = irradiance_map(env, ref.size, method)
    rel = relative_error(approx.data, ref.data)
    return {"mean": float(rel.mean()), "max": float(rel.max())}


def direct_irradiance(env: EnvMap, normal: ArrayLike) -> NDArray[np.float64]:
    """E(n) for one normal by direct float64 integration over every texel: (3,) -> (C,).

    The oracle for :func:`irradiance` with ``method="brute"``; cost O(texels).
    """
    n = as_array("normal", normal, shape=(3,))
    n = n / np.linalg.norm(n)
    d, w, _ = _texels(_budget.check_env(env))
    cos = np.maximum(d @ n, 0.0)
    return np.asarray((cos[:, None] * w).sum(axis=0))
