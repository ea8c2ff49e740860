"""Chordal error of tessellations: grid cells, triangles and the cells' split requests.

For a triangle with parameter-space corners (u_k, v_k) and 3-D corners S(u_k, v_k), the chordal
error at a parameter point inside it is |S(u, v) - L(u, v)|, where L interpolates the corners
linearly (barycentrically) in parameter space; it bounds the distance from the surface to the
mesh from above. Cells of a rectilinear grid are measured on a (k+1) x (k+1) sub-grid, each
split along its shorter 3-D diagonal; triangles on barycentric samples of a k-grid.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .nurbs import NurbsSurface

__all__ = ["grid_chordal_error", "triangle_chordal_error", "surface_normals_grid"]

F64 = NDArray[np.float64]


def _diagonals(p00: F64, p10: F64, p01: F64, p11: F64) -> NDArray[np.bool_]:
    """True where a cell is split along 00-11 (the shorter 3-D diagonal), else along 10-01."""
    return np.linalg.norm(p11 - p00, axis=-1) <= np.linalg.norm(p10 - p01, axis=-1)


def _sqnorm(x: F64) -> F64:
    return np.einsum("...x,...x->...", x, x)


def _block_errors(blk: F64, diag_a: NDArray[np.bool_], chords: bool = True) -> tuple[F64, F64, F64]:
    """Chordal error of each cell's two triangles, and of its u and v iso-curve chords.

    blk (nu, nv, k+1, k+1, d); returns three (nu, nv) arrays (triangles, along u, along v);
    the last two are zeros unless ``chords``.
    """
    k = blk.shape[2] - 1
    s = (np.arange(k + 1) / k)[:, None, None]  # local u, axis a
    t = (np.arange(k + 1) / k)[None, :, None]  # local v, axis b
    d = blk - blk[:, :, :1, :1]  # relative to corner 00
    d10 = d[:, :, -1:, :1]
    d01 = d[:, :, :1, -1:]
    d11 = d[:, :, -1:, -1:]
    e_tri = np.empty(blk.shape[:2])
    ia = diag_a
    if np.any(ia):  # diagonal 00-11: s >= t -> (00, 10, 11), else (00, 11, 01)
        da, a10, a01, a11 = d[ia], d10[ia], d01[ia], d11[ia]
        lin = np.where(s >= t, s * a10 + t * (a11 - a10), s * (a11 - a01) + t * a01)
        e_tri[ia] = _sqnorm(da - lin).max(axis=(1, 2))
    ib = ~diag_a
    if np.any(ib):  # diagonal 10-01: s + t <= 1 -> (00, 10, 01), else (10, 11, 01)
        db, b10, b01, b11 = d[ib], d10[ib], d01[ib], d11[ib]
        lin = np.where(
            s + t <= 1.0,
            s * b10 + t * b01,
            b11 + (1.0 - s) * (b01 - b11) + (1.0 - t) * (b10 - b11),
        )
        e_tri[ib] = _sqnorm(db - lin).max(axis=(1, 2))
    e_tri = np.sqrt(e_tri)
    if not chords:
        z = np.zeros_like(e_tri)
        return e_tri, z, z
    row0, row1 = d[:, :, :1], d[:, :, -1:]
    e_u = np.sqrt(_sqnorm(d - (row0 + s * (row1 - row0))).max(axis=(2, 3)))
    col0, col1 = d[:, :, :, :1], d[:, :, :, -1:]
    e_v = np.sqrt(_sqnorm(d - (col0 + t * (col1 - col0))).max(axis=(2, 3)))
    return e_tri, e_u, e_v


def grid_chordal_error(surface: NurbsSurface, us: F64, vs: F64, k: int = 12) -> float:
    """Measured chordal error of the grid us x vs (two triangles per cell, shorter diagonal).

    Samples each cell on a (k+1) x (k+1) sub-grid; returns the maximum |S - L|.
    """
    us, vs = np.asarray(us, np.float64), np.asarray(vs, np.float64)
    return float(_cell_errors(surface, us, vs, k, chords=False)[0].max(initial=0.0))


def _bary_samples(k: int) -> F64:
    """Barycentric sample points of a triangle on a k-grid: (m, 3) rows summing to 1."""
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    keep = i + j <= k
    a, b = i[keep] / k, j[keep] / k
    return np.stack([1.0 - a - b, a, b], -1)


def triangle_chordal_error(
    surface: NurbsSurface, uv: F64, points: F64, triangles: NDArray[np.int64], k: int = 8
) -> F64:
    """Per-triangle chordal error: max over barycentric samples of |S(uv) - L(uv)|, (t,).

    uv (n, 2) parameters and points (n, 3) of the mesh vertices; triangles (t, 3).
    """
    bc = _bary_samples(k)  # (m, 3)
    out = np.empty(len(triangles))
    chunk = max(1, 400_000 // len(bc))
    for s in range(0, len(triangles), chunk):  # bounded memory; vectorized inside
        tri = triangles[s : s + chunk]
        suv = np.einsum("mc,tcx->tmx", bc, uv[tri]).reshape(-1, 2)
        lin = np.einsum("mc,tcx->tmx", bc, points[tri])
        srf = surface.evaluate(suv[:, 0], suv[:, 1]).reshape(lin.shape)
        out[s : s + chunk] = np.linalg.norm(srf - lin, axis=-1).max(axis=1)
    return out


def surface_normals_grid(surface: NurbsSurface, us: F64, vs: F64) -> F64:
    """Unit normals S_u x S_v on a grid (len(us), len(vs), 3); collapsed edges get the limit."""
    d = surface.grid_derivatives(us, vs, 1)
    n = np.cross(d[1, 0], d[0, 1])
    uu, vv = np.meshgrid(us, vs, indexing="ij")
    out = surface._fix_degenerate(uu.ravel(), vv.ravel(), n.reshape(-1, 3))
    return out.reshape(n.shape)


def _angle(a: F64, b: F64) -> F64:
    c = np.clip(np.einsum("...x,...x->...", a, b), -1.0, 1.0)
    return np.arccos(c)


def _interval_errors(
    surface: NurbsSurface, ua: F64, ub: F64, va: F64, vb: F64, k: int, chords: bool = True
) -> F64:
    """(3, nI, nJ) errors (triangles, along u, along v) of the cells [ua, ub] x [va, vb].

    Each cell is sampled on a (k+1) x (k+1) sub-grid; evaluated in chunks of u intervals so the
    sub-sampled grid stays below ~1 M points.
    """
    s = np.arange(k + 1) / k
    fv = (va[:, None] + (vb - va)[:, None] * s).ravel()
    ni, nj = len(ua), len(va)
    out = np.empty((3, ni, nj))
    rows = max(1, 1_000_000 // ((k + 1) * max(len(fv), 1)))
    for a in range(0, ni, rows):
        b = min(ni, a + rows)
        fu = (ua[a:b, None] + (ub[a:b] - ua[a:b])[:, None] * s).ravel()
        fine = surface.evaluate_grid(fu, fv)
        blk = fine.reshape(b - a, k + 1, nj, k + 1, -1).transpose(0, 2, 1, 3, 4)
        d = _diagonals(blk[:, :, 0, 0], blk[:, :, -1, 0], blk[:, :, 0, -1], blk[:, :, -1, -1])
        out[:, a:b] = _block_errors(blk, d, chords)
    return out


def _cell_errors(
    surface: NurbsSurface, us: F64, vs: F64, k: int, chords: bool = True
) -> tuple[F64, F64, F64]:
    """(triangle, along-u, along-v) chordal errors of every cell of the grid, (nu, nv) each."""
    out = _interval_errors(surface, us[:-1], us[1:], vs[:-1], vs[1:], k, chords)
    return out[0], out[1], out[2]


def _survivors(new: F64, old: F64) -> NDArray[np.int64]:
    """For each interval of ``new``, the index of the same interval in ``old``, else -1."""
    na, nb = new[:-1], new[1:]
    idx = np.clip(np.searchsorted(old, na), 0, len(old) - 2)
    ok = (old[idx] == na) & (old[idx + 1] == nb)
    return np.where(ok, idx, -1)


_ALL3 = np.arange(3)


class _CellCache:
    """Cell errors of one surface's grid, recomputed only for new rows and columns."""

    def __init__(self, surface: NurbsSurface, k: int) -> None:
        self.surface, self.k = surface, k
        self.us: F64 | None = None
        self.vs: F64 = np.zeros(0)
        self.err: F64 = np.zeros((3, 0, 0))

    def errors(self, us: F64, vs: F64) -> F64:
        if self.us is None:
            err = _interval_errors(self.surface, us[:-1], us[1:], vs[:-1], vs[1:], self.k)
        else:
            iu, iv = _survivors(us, self.us), _survivors(vs, self.vs)
            ku, kv = iu >= 0, iv >= 0
            err = np.empty((3, len(us) - 1, len(vs) - 1))
            err[np.ix_(_ALL3, np.flatnonzero(ku), np.flatnonzero(kv))] = self.err[
                np.ix_(_ALL3, iu[ku], iv[kv])
            ]
            nu_new = np.flatnonzero(~ku)
            if len(nu_new):
                err[:, nu_new, :] = _interval_errors(
                    self.surface, us[nu_new], us[nu_new + 1], vs[:-1], vs[1:], self.k
                )
            nv_new = np.flatnonzero(~kv)
            old_u = np.flatnonzero(ku)
            if len(nv_new) and len(old_u):
                err[np.ix_(_ALL3, old_u, nv_new)] = _interval_errors(
                    self.surface, us[old_u], us[old_u + 1], vs[nv_new], vs[nv_new + 1], self.k
                )
        self.us, self.vs, self.err = us.copy(), vs.copy(), err
        return err


def _error_splits(
    cache: _CellCache, us: F64, vs: F64, target: float
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    e, eu, ev = cache.errors(us, vs)
    bad = e > target
    big = np.maximum(eu, ev)
    twist = bad & (big < 0.25 * e)
    su = (bad & (eu >= 0.5 * big)) | twist
    sv = (bad & (ev >= 0.5 * big)) | twist
    return su, sv


def _split_requests(
    cache: _CellCache,
    us: F64,
    vs: F64,
    target: float,
    max_angle: float | None,
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Which u intervals and v intervals to bisect: ((nu,), (nv,)) boolean."""
    surface = cache.surface
    su, sv = _error_splits(cache, us, vs, target)
    if max_angle is not None:
        n = surface_normals_grid(surface, us, vs)
        au = _angle(n[1:], n[:-1])  # (nu, nv+1)
        av = _angle(n[:, 1:], n[:, :-1])  # (nu+1, nv)
        ad = np.maximum(_angle(n[1:, 1:], n[:-1, :-1]), _angle(n[1:, :-1], n[:-1, 1:]))
        su |= (np.maximum(au[:, 1:], au[:, :-1]) > max_angle) | (ad > max_angle)
        sv |= (np.maximum(av[1:], av[:-1]) > max_angle) | (ad > max_angle)
    return np.asarray(su.any(axis=1)), np.asarray(sv.any(axis=0))
