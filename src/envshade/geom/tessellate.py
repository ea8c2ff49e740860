"""Adaptive tessellation of NURBS surfaces to a chordal tolerance, crack-free across shared edges.

Error measure. For a triangle of the mesh with parameter-space corners (u_k, v_k) and 3-D
corners S(u_k, v_k), the chordal error at a parameter point inside it is |S(u, v) - L(u, v)|,
where L interpolates the corners linearly (barycentrically) in parameter space. Since L(u, v)
lies on the triangle, this bounds the distance from the surface to the mesh from above. The
tessellator measures it on a dense sub-grid of every cell (``check`` samples per cell edge) and
refines until it is at most ``tol``; the achieved value it reports is re-measured on a finer
sub-grid (``measure`` samples per edge).

Refinement. Each surface gets a rectilinear parameter grid that starts at its knots (so no cell
straddles a knot) and is refined by bisecting columns and rows: a cell whose error exceeds the
target splits its u interval when the error along u (iso-curve chords) dominates, its v interval
when that along v does, and both when neither does (twist). With ``max_angle`` a cell also splits
where the unit normals at two corners of a cell (sides or diagonals) differ by more than that
angle, so the normals at the ends of every mesh edge are within ``max_angle``.

Shared edges. Boundary edges of different surfaces (or of one closed surface) that coincide
with the same parametrisation (up to reversal), like the teapot's patch seams, are detected by
sampling. By default (``conform="edges"``) every surface keeps its own grid; each shared edge
is then sampled at the union of both sides' breaks, and a boundary cell that gains samples is
fanned from its centre, so both sides carry exactly the same edge vertices: after welding the
mesh has no cracks and no T-junctions. With ``conform="classes"`` the parameter directions of
shared edges are instead joined into classes (union-find with a reversal parity) that share
one break list, giving identical tensor grids across every seam.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError
from .mesh import Mesh
from .nurbs import NurbsSurface
from .patches import weld_close

__all__ = [
    "Tessellation",
    "refine_grids",
    "tessellate_surfaces",
    "grid_chordal_error",
    "triangle_chordal_error",
    "surface_normals_grid",
]

F64 = NDArray[np.float64]


@dataclass
class Tessellation:
    """Result of a tessellation: the welded mesh and what was achieved.

    mesh : triangle Mesh with per-vertex unit normals and (u, v) of the surface that produced
    each vertex; chordal_error : measured maximum over all triangles (model units);
    max_normal_angle : largest angle (radians) between the surface normals at two corners of
    a grid cell (for trimmed surfaces: at the two ends of a mesh edge);
    grids : per input surface, the (u values, v values) of its adaptive grid (for a trimmed
    surface, the grid that seeded its interior).
    """

    mesh: Mesh
    chordal_error: float
    max_normal_angle: float
    grids: list[tuple[F64, F64]] = field(default_factory=list)


# --------------------------------------------------------------------------------------------
# Error of a grid of cells
# --------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------
# Shared edges: union-find over (surface, direction) with a reversal parity
# --------------------------------------------------------------------------------------------
class _Classes:
    def __init__(self, n: int) -> None:
        self.parent = list(range(n))
        self.parity = [0] * n

    def find(self, x: int) -> tuple[int, int]:
        par = 0
        root = x
        while self.parent[root] != root:
            par ^= self.parity[root]
            root = self.parent[root]
        # path compression
        y, py = x, par
        while self.parent[y] != y:
            nxt, pn = self.parent[y], py ^ self.parity[y]
            self.parent[y], self.parity[y] = root, py
            y, py = nxt, pn
        return root, par

    def union(self, a: int, b: int, rel: int) -> None:
        ra, pa = self.find(a)
        rb, pb = self.find(b)
        if ra == rb:
            return  # already joined (a conflicting parity is left alone)
        self.parent[rb] = ra
        self.parity[rb] = pa ^ pb ^ rel


_FRACS = np.array([0.0, 0.131, 0.377, 0.5, 0.713, 0.89, 1.0])


def _edge_samples(surfaces: Sequence[NurbsSurface]) -> tuple[F64, list[tuple[int, int]]]:
    """Samples (E, len(_FRACS), 3) of every boundary edge and its (surface, direction) node."""
    samples = []
    nodes = []
    for si, s in enumerate(surfaces):
        (u0, u1), (v0, v1) = s.domain
        fu = u0 + _FRACS * (u1 - u0)
        fv = v0 + _FRACS * (v1 - v0)
        samples.append(s.evaluate(fu, np.full_like(fu, v0)))  # v = v0, runs with u
        samples.append(s.evaluate(fu, np.full_like(fu, v1)))
        samples.append(s.evaluate(np.full_like(fv, u0), fv))  # u = u0, runs with v
        samples.append(s.evaluate(np.full_like(fv, u1), fv))
        nodes += [(si, 0), (si, 0), (si, 1), (si, 1)]
    return np.stack(samples), nodes


def _edge_pairs(surfaces: Sequence[NurbsSurface], tol: float) -> list[tuple[int, int, int]]:
    """Coinciding boundary edges: (edge a, edge b, reversed?) with edge id 4 * surface + k.

    k = 0: v = v0 and k = 1: v = v1 (both run with u); k = 2: u = u0, k = 3: u = u1 (with v).
    Edges match when samples at the same fractions of their parameter range agree (forward or
    reversed) within ``tol``; collapsed edges never match.
    """
    if not surfaces or surfaces[0].dim != 3:
        return []
    smp, _ = _edge_samples(surfaces)
    length = np.linalg.norm(np.diff(smp, axis=1), axis=-1).sum(axis=1)
    live = np.flatnonzero(length > 10 * tol)
    if len(live) < 2:
        return []
    from scipy.spatial import cKDTree

    mid = smp[live, 3]
    pairs = cKDTree(mid).query_pairs(tol, output_type="ndarray")
    out = []
    for a, b in pairs.tolist():
        ea, eb = int(live[a]), int(live[b])
        fwd = np.abs(smp[ea] - smp[eb]).max()
        rev = np.abs(smp[ea] - smp[eb][::-1]).max()
        if min(fwd, rev) > tol:
            continue
        out.append((ea, eb, 0 if fwd <= rev else 1))
    return out


def _shared_edges(surfaces: Sequence[NurbsSurface], tol: float) -> _Classes:
    """Join the parameter directions of coinciding boundary edges (same or reversed)."""
    cls = _Classes(2 * len(surfaces))
    for ea, eb, rel in _edge_pairs(surfaces, tol):
        na = 2 * (ea // 4) + (ea % 4) // 2
        nb = 2 * (eb // 4) + (eb % 4) // 2
        cls.union(na, nb, rel)
    return cls


# --------------------------------------------------------------------------------------------
# The tessellator
# --------------------------------------------------------------------------------------------
def _knot_fractions(knots: F64, degree: int) -> F64:
    a, b = knots[degree], knots[-degree - 1]
    return (np.unique(knots[degree : len(knots) - degree]) - a) / (b - a)


def _dedupe(x: F64, eps: float = 1e-12) -> F64:
    x = np.unique(np.clip(x, 0.0, 1.0))
    keep = np.concatenate([[True], np.diff(x) > eps])
    x = x[keep]
    x[0], x[-1] = 0.0, 1.0
    return x


def refine_grids(
    surfaces: Sequence[NurbsSurface],
    tol: float,
    max_angle: float | None = None,
    max_segments: int = 4096,
    check: int = 8,
    match_tol: float | None = None,
    couple: bool = True,
) -> list[tuple[F64, F64]]:
    """Adaptive rectilinear parameter grids (us, vs) per surface.

    Refines until every cell's chordal error (on a ``check`` sub-grid) is <= 0.9 tol and, with
    ``max_angle``, adjacent corner normals differ by at most that angle. With ``couple`` the
    directions of shared edges are joined into classes with one break list (identical grids
    on both sides of every shared edge); without, every surface is refined on its own.
    """
    surfs = list(surfaces)
    if match_tol is None:
        allpts = np.concatenate([s.control_points.reshape(-1, s.dim) for s in surfs])
        match_tol = 1e-7 * max(float(np.ptp(allpts, axis=0).max()), 1e-300)
    cls = _shared_edges(surfs, match_tol) if couple else _Classes(2 * len(surfs))
    nn = 2 * len(surfs)
    roots = [cls.find(i) for i in range(nn)]
    breaks: dict[int, F64] = {}
    for i in range(nn):
        s = surfs[i // 2]
        deg, kn = (s.degree_u, s.knots_u) if i % 2 == 0 else (s.degree_v, s.knots_v)
        f = _knot_fractions(kn, deg)
        if deg > 1:  # start with two samples per span on curved directions
            f = np.concatenate([f, 0.5 * (f[1:] + f[:-1])])
        r, par = roots[i]
        f = 1.0 - f if par else f
        breaks[r] = _dedupe(np.concatenate([breaks.get(r, np.zeros(0)), f]))

    def own(i: int) -> F64:
        r, par = roots[i]
        b = breaks[r]
        return (1.0 - b[::-1]) if par else b

    def params(i: int) -> F64:
        s = surfs[i // 2]
        (a, b) = s.domain[i % 2]
        f = own(i)
        out = a + f * (b - a)
        out[0], out[-1] = a, b
        return out

    target = 0.9 * tol
    caches = [_CellCache(s, check) for s in surfs]
    for _ in range(64):
        split: dict[int, set[int]] = {}
        for si in range(len(surfs)):
            us, vs = params(2 * si), params(2 * si + 1)
            ru, rv = _split_requests(caches[si], us, vs, target, max_angle)
            for node, req in ((2 * si, ru), (2 * si + 1, rv)):
                r, par = roots[node]
                idx = np.flatnonzero(req)
                if par:
                    idx = len(req) - 1 - idx
                split.setdefault(r, set()).update(idx.tolist())
        grew = False
        for r, req_set in split.items():
            b = breaks[r]
            if not req_set or len(b) - 1 >= max_segments:
                continue
            ii = np.fromiter(req_set, dtype=np.int64)
            breaks[r] = np.sort(np.concatenate([b, 0.5 * (b[ii] + b[ii + 1])]))
            grew = True
        if not grew:
            break

    return [(params(2 * si), params(2 * si + 1)) for si in range(len(surfs))]


@dataclass
class _PatchMesh:
    pts: F64
    nrm: F64
    uv: F64
    tri: NDArray[np.int64]
    fan: NDArray[np.int64]
    fan_cell: NDArray[np.int64]


def _edge_extras(
    surfs: Sequence[NurbsSurface], grids: list[tuple[F64, F64]], pairs: list[tuple[int, int, int]]
) -> list[F64]:
    """Per edge (4 per surface), the parameters its neighbour samples that it does not."""
    fr = []
    for s, (us, vs) in zip(surfs, grids, strict=True):
        (a0, a1), (b0, b1) = s.domain
        fu = (us - a0) / (a1 - a0)
        fv = (vs - b0) / (b1 - b0)
        fr += [fu, fu, fv, fv]
    got: list[list[F64]] = [[] for _ in fr]
    for ea, eb, rel in pairs:
        got[ea].append(1.0 - fr[eb] if rel else fr[eb])
        got[eb].append(1.0 - fr[ea] if rel else fr[ea])
    out = []
    for e, own in enumerate(fr):
        if not got[e]:
            out.append(np.zeros(0))
            continue
        cand = np.unique(np.concatenate(got[e]))
        i = np.clip(np.searchsorted(own, cand), 1, len(own) - 1)
        d = np.minimum(np.abs(cand - own[i - 1]), np.abs(cand - own[i]))
        x = cand[(d > 1e-12) & (cand > 0.0) & (cand < 1.0)]
        s = surfs[e // 4]
        lo, hi = s.domain[0] if e % 4 < 2 else s.domain[1]
        out.append(lo + x * (hi - lo))
    return out


def _patch_mesh(s: NurbsSurface, us: F64, vs: F64, extras: list[F64]) -> _PatchMesh:
    """One surface's grid triangles, with cells that carry extra edge samples fanned."""
    nu, nv = len(us), len(vs)
    p = s.evaluate_grid(us, vs)
    n = surface_normals_grid(s, us, vs)
    uu, vv = np.meshgrid(us, vs, indexing="ij")
    uv = [np.stack([uu, vv], -1).reshape(-1, 2)]
    i, j = np.meshgrid(np.arange(nu - 1), np.arange(nv - 1), indexing="ij")
    c00 = i * nv + j
    c10 = c00 + nv
    c01 = c00 + 1
    c11 = c10 + 1
    # Cells that gained samples on their boundary become convex polygons in parameter space:
    # every vertex gets a perimeter position (corners 0..3 counter-clockwise from 00, extras in
    # between), vertices are sorted by (cell, position) and fanned from the cell's centre.
    nxt = nu * nv
    (a0, a1), (b0, b1) = s.domain
    e_cell, e_pos, e_idx = [], [], []
    for k, x in enumerate(extras):  # the four edges
        if not len(x):
            continue
        if k < 2:
            ci = np.clip(np.searchsorted(us, x) - 1, 0, nu - 2)
            cj = np.full(len(x), 0 if k == 0 else nv - 2)
            uv.append(np.stack([x, np.full(len(x), b0 if k == 0 else b1)], -1))
            f = (x - us[ci]) / (us[ci + 1] - us[ci])
            pos = f if k == 0 else 3.0 - f
        else:
            cj = np.clip(np.searchsorted(vs, x) - 1, 0, nv - 2)
            ci = np.full(len(x), 0 if k == 2 else nu - 2)
            uv.append(np.stack([np.full(len(x), a0 if k == 2 else a1), x], -1))
            f = (x - vs[cj]) / (vs[cj + 1] - vs[cj])
            pos = 4.0 - f if k == 2 else 1.0 + f
        e_cell.append(ci * (nv - 1) + cj)
        e_pos.append(pos)
        e_idx.append(nxt + np.arange(len(x)))
        nxt += len(x)
    diag = _diagonals(p[:-1, :-1], p[1:, :-1], p[:-1, 1:], p[1:, 1:])
    ta = np.where(diag[..., None], np.stack([c00, c10, c11], -1), np.stack([c00, c10, c01], -1))
    tb = np.where(diag[..., None], np.stack([c00, c11, c01], -1), np.stack([c10, c11, c01], -1))
    plain = np.ones((nu - 1) * (nv - 1), bool)
    fan = np.zeros((0, 3), np.int64)
    fan_cell = np.zeros((0, 2), np.int64)
    if e_cell:
        ecell = np.concatenate(e_cell)
        cells = np.unique(ecell)
        plain[cells] = False
        ci, cj = cells // (nv - 1), cells % (nv - 1)
        corners = np.stack([c00[ci, cj], c10[ci, cj], c11[ci, cj], c01[ci, cj]], -1)
        v_cell = np.concatenate([np.repeat(cells, 4), ecell])
        v_pos = np.concatenate([np.tile(np.arange(4.0), len(cells)), np.concatenate(e_pos)])
        v_idx = np.concatenate([corners.ravel(), np.concatenate(e_idx)])
        order = np.lexsort((v_pos, v_cell))
        v_cell, v_idx = v_cell[order], v_idx[order]
        start = np.r_[True, v_cell[1:] != v_cell[:-1]]
        gstart = np.maximum.accumulate(np.where(start, np.arange(len(v_cell)), 0))
        nxt_i = np.arange(1, len(v_cell) + 1)
        end = np.r_[v_cell[1:] != v_cell[:-1], True]
        nxt_i[end] = gstart[end]
        slot = np.searchsorted(cells, v_cell)
        ctr = nxt + slot
        uv.append(np.stack([0.5 * (us[ci] + us[ci + 1]), 0.5 * (vs[cj] + vs[cj + 1])], -1))
        fan = np.stack([ctr, v_idx, v_idx[nxt_i]], -1)
        fan_cell = np.stack([ci[slot], cj[slot]], -1)
    uv_all = np.concatenate(uv)
    extra_uv = uv_all[nu * nv :]
    pts = p.reshape(-1, 3)
    nrm = n.reshape(-1, 3)
    if len(extra_uv):
        pts = np.concatenate([pts, s.evaluate(extra_uv[:, 0], extra_uv[:, 1])])
        nrm = np.concatenate([nrm, s.normals(extra_uv[:, 0], extra_uv[:, 1])])
    pl = plain.reshape(nu - 1, nv - 1)
    tri = np.concatenate([ta[pl], tb[pl]]).reshape(-1, 3)
    return _PatchMesh(pts, nrm, uv_all, tri.astype(np.int64), fan.astype(np.int64), fan_cell)


def tessellate_surfaces(
    surfaces: Sequence[NurbsSurface],
    tol: float,
    max_angle: float | None = None,
    max_segments: int = 4096,
    check: int = 8,
    measure: int = 12,
    weld_tol: float | None = None,
    conform: str = "edges",
) -> Tessellation:
    """Tessellate untrimmed 3-D surfaces into one welded, crack-free triangle mesh.

    tol : chordal tolerance (model units); max_angle : optional normal tolerance (radians)
    between adjacent grid corners; max_segments : cap on intervals per direction; check /
    measure : sub-samples per cell edge while refining / when reporting the achieved error.
    Refinement aims at 0.9 tol on the ``check`` sub-grid; the returned ``chordal_error`` is
    re-measured on the ``measure`` sub-grid.

    conform : how shared edges get identical samples. ``"edges"`` (default): every surface is
    refined on its own, each shared edge is then sampled at the union of both sides' breaks,
    and a grid cell that gets extra samples on its boundary is fanned from its centre (a
    convex polygon in parameter space), so both sides carry the same vertices and the welded
    mesh has neither cracks nor T-junctions. ``"classes"``: the directions of shared edges are
    joined into classes sharing one break list (identical tensor grids across every seam;
    simpler, but refinement spreads along chains of patches).
    """
    surfs = list(surfaces)
    if not surfs:
        raise EnvshadeError("nothing to tessellate: no surfaces")
    if not tol > 0:
        raise EnvshadeError(f"tol must be positive, got {tol:g}")
    for s in surfs:
        if s.dim != 3:
            raise EnvshadeError(f"surfaces must be 3-D to tessellate, got dim {s.dim}")
    allpts = np.concatenate([s.control_points.reshape(-1, 3) for s in surfs])
    scale = max(float(np.ptp(allpts, axis=0).max()), 1e-300)
    match_tol = 1e-7 * scale if weld_tol is None else weld_tol
    if conform == "classes":
        grids = refine_grids(surfs, tol, max_angle, max_segments, check, match_tol)
        pairs: list[tuple[int, int, int]] = []
    elif conform == "edges":
        grids = refine_grids(surfs, tol, max_angle, max_segments, check, match_tol, couple=False)
        pairs = _edge_pairs(surfs, match_tol)
    else:
        raise EnvshadeError(f"conform must be 'edges' or 'classes', got {conform!r}")
    for _ in range(12):
        extras = _edge_extras(surfs, grids, pairs)
        parts = [
            _patch_mesh(s, us, vs, extras[4 * si : 4 * si + 4])
            for si, (s, (us, vs)) in enumerate(zip(surfs, grids, strict=True))
        ]
        fan_err = [
            triangle_chordal_error(s, pm.uv, pm.pts, pm.fan, check) if len(pm.fan) else None
            for s, pm in zip(surfs, parts, strict=True)
        ]
        grew = False
        for si, fe in enumerate(fan_err):
            if fe is None or not np.any(fe > 0.9 * tol):
                continue
            cells = np.unique(parts[si].fan_cell[fe > 0.9 * tol], axis=0)
            us, vs = grids[si]
            nu_i = np.unique(cells[:, 0])
            nv_j = np.unique(cells[:, 1])
            grids[si] = (
                np.sort(np.concatenate([us, 0.5 * (us[nu_i] + us[nu_i + 1])])),
                np.sort(np.concatenate([vs, 0.5 * (vs[nv_j] + vs[nv_j + 1])])),
            )
            grew = True
        if not grew:
            break
    pts_all, nrm_all, uv_all, tri_all = [], [], [], []
    err = 0.0
    ang = 0.0
    base = 0
    for s, (us, vs), pm in zip(surfs, grids, parts, strict=True):
        err = max(err, grid_chordal_error(s, us, vs, measure))
        if len(pm.fan):
            err = max(err, float(triangle_chordal_error(s, pm.uv, pm.pts, pm.fan, measure).max()))
        n = pm.nrm[: len(us) * len(vs)].reshape(len(us), len(vs), 3)
        a1 = _angle(n[1:], n[:-1])
        a2 = _angle(n[:, 1:], n[:, :-1])
        a3 = np.maximum(_angle(n[1:, 1:], n[:-1, :-1]), _angle(n[1:, :-1], n[:-1, 1:]))
        ang = max(ang, *(float(x.max(initial=0.0)) for x in (a1, a2, a3)))
        pts_all.append(pm.pts)
        nrm_all.append(pm.nrm)
        uv_all.append(pm.uv)
        tri_all.append(np.concatenate([pm.tri, pm.fan]) + base)
        base += len(pm.pts)
    pts = np.concatenate(pts_all)
    nrm = np.concatenate(nrm_all)
    uv = np.concatenate(uv_all)
    tri = np.concatenate(tri_all)
    lab, k = weld_close(pts, match_tol)
    first = np.full(k, len(pts), dtype=np.int64)
    np.minimum.at(first, lab, np.arange(len(pts)))
    acc = np.zeros((k, 3))
    np.add.at(acc, lab, nrm)
    acc /= np.maximum(np.linalg.norm(acc, axis=1, keepdims=True), 1e-300)
    t = lab[tri]
    keep = (t[:, 0] != t[:, 1]) & (t[:, 1] != t[:, 2]) & (t[:, 0] != t[:, 2])
    mesh = Mesh(pts[first], t[keep], normals=acc, uvs=uv[first])
    return Tessellation(mesh, err, ang, [(np.asarray(u), np.asarray(v)) for u, v in grids])
