"""Shared edges between surfaces: detection, classes of shared directions, conforming samples.

Boundary edges of different surfaces (or of one closed surface) that coincide with the same
parametrisation (up to reversal) are found by sampling (:func:`_edge_pairs`). Either their
parameter directions are joined into classes (union-find with a reversal parity,
:func:`_shared_edges`) that share one break list, or each edge gets the samples its neighbour
has that it lacks (:func:`_edge_extras`) and the grid cells that gain them are fanned from
their centres (:func:`_patch_mesh`), so both sides carry the same edge vertices.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .chordal import _diagonals, surface_normals_grid
from .nurbs import NurbsSurface

F64 = NDArray[np.float64]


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
