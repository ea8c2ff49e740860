"""Trimmed surfaces: trim loops in parameter space, region queries and trimmed tessellation.

A trim loop is a closed chain of pieces in the (u, v) plane, each a 2-D :class:`NurbsCurve` or
a polyline (k, 2). Outer loops run counter-clockwise and holes clockwise (``conventions.py``);
the region kept is where the winding numbers of all loops add up to more than zero, so a
point inside an outer loop and inside one of its holes is cut away.

Trimmed tessellation (:func:`tessellate_trimmed`) is a conforming constrained Delaunay
refinement in the surface's parameter plane, scaled so that the adaptive grid of the untrimmed
surface (:func:`~envshade.geom.tessellate.refine_grids`) has unit spacing on average:

1. Every trim piece is sampled adaptively on the true trim curve until the 3-D chord of each
   segment deviates from the surface curve by at most 0.9 tol and the segment is no longer
   than the average grid spacing. These samples are the mesh boundary: boundary vertices lie
   on the trim curves (to rounding), with no stair-steps.
2. The grid points inside the region that do not encroach upon a boundary segment (lie in its
   diametral circle) seed the interior.
3. Delaunay triangulation (scipy/Qhull). A boundary segment that is not an edge, or that a
   point encroaches upon, is split at its parameter midpoint on the trim curve (Ruppert
   1995). Once all segments are edges, the triangles connected without crossing a segment
   form regions (sparse connected components), and one winding-number test per region keeps
   those inside.
4. Triangles with an angle below ``min_angle`` (default 20 degrees, in the scaled parameter
   plane) or a chordal error above 0.9 tol get their circumcentre inserted, or, when that would
   encroach upon a boundary segment, the segment is split instead; steps 3-4 repeat (the
   errors of unchanged triangles are cached between rounds).

The result has per-vertex normals and (u, v) uvs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import Delaunay, cKDTree

from ..errors import EnvshadeError
from .mesh import Mesh
from .nurbs import NurbsCurve, NurbsSurface
from .tessellate import Tessellation, refine_grids, triangle_chordal_error

__all__ = [
    "TrimLoop",
    "TrimmedSurface",
    "winding_numbers",
    "tessellate_trimmed",
    "tessellate_all",
    "min_angles",
]

F64 = NDArray[np.float64]
Piece = NurbsCurve | NDArray[np.float64]


def _piece_eval(piece: Piece, t: F64) -> F64:
    """Point of a piece at t in [0, 1] (fraction of its domain): (n, 2)."""
    if isinstance(piece, NurbsCurve):
        a, b = piece.domain
        return piece.evaluate(a + np.clip(t, 0.0, 1.0) * (b - a))
    k = len(piece) - 1
    s = np.clip(t, 0.0, 1.0) * k
    i = np.minimum(s.astype(np.int64), k - 1)
    f = (s - i)[:, None]
    return piece[i] * (1.0 - f) + piece[i + 1] * f


def _piece_breaks(piece: Piece) -> F64:
    """Initial fractions of a piece: its knots (4 per span) or its polyline vertices."""
    if isinstance(piece, NurbsCurve):
        a, b = piece.domain
        kn = (np.unique(piece.knots[piece.degree : len(piece.knots) - piece.degree]) - a) / (b - a)
        sub = 4 if piece.degree > 1 else 1
        f = (kn[:-1, None] + np.diff(kn)[:, None] * (np.arange(sub) / sub)).ravel()
        return np.concatenate([f, [1.0]])
    return np.linspace(0.0, 1.0, len(piece))


class TrimLoop:
    """A closed loop of trim pieces in parameter space.

    pieces : sequence of 2-D NurbsCurve or (k, 2) polylines, each starting where the previous
    one ends; the last ends where the first starts (within ``gap`` in parameter units).
    """

    def __init__(self, pieces: Sequence[NurbsCurve | ArrayLike], gap: float = 1e-9) -> None:
        ps: list[Piece] = []
        for i, p in enumerate(pieces):
            if isinstance(p, NurbsCurve):
                if p.dim != 2:
                    raise EnvshadeError(f"trim curve {i}: must be 2-D (u, v), got dim {p.dim}")
                ps.append(p)
            else:
                a = np.asarray(p, dtype=np.float64)
                if a.ndim != 2 or a.shape[1] != 2 or len(a) < 2:
                    raise EnvshadeError(f"trim polyline {i}: must be (k >= 2, 2), got {a.shape}")
                if not np.all(np.isfinite(a)):
                    raise EnvshadeError(f"trim polyline {i}: must be finite numbers")
                ps.append(a)
        if not ps:
            raise EnvshadeError("trim loop: has no pieces")
        ends = [
            (_piece_eval(p, np.array([0.0]))[0], _piece_eval(p, np.array([1.0]))[0]) for p in ps
        ]
        span = max(float(np.ptp(np.concatenate([e for pair in ends for e in pair]).reshape(-1, 2),
                                axis=0).max()), 1.0)  # fmt: skip
        for i in range(len(ps)):
            e, s = ends[i][1], ends[(i + 1) % len(ps)][0]
            if np.linalg.norm(e - s) > gap * span:
                what = "the first piece's start" if i == len(ps) - 1 else f"piece {i + 1}'s start"
                raise EnvshadeError(
                    f"trim loop is open: piece {i} ends at ({e[0]:g}, {e[1]:g}) but {what} is at "
                    f"({s[0]:g}, {s[1]:g})"
                )
        self.pieces: tuple[Piece, ...] = tuple(ps)
        poly = self.polyline(64)
        if abs(_signed_area(poly)) < 1e-300:
            raise EnvshadeError("trim loop encloses no area")

    def polyline(self, per_piece: int = 64) -> F64:
        """(m, 2) closed polyline (first point not repeated) sampling every piece."""
        out = []
        for p in self.pieces:
            br = _piece_breaks(p)
            t = np.unique(np.concatenate([br, np.linspace(0.0, 1.0, per_piece + 1)]))
            out.append(_piece_eval(p, t[:-1]))
        return np.concatenate(out)

    @property
    def is_outer(self) -> bool:
        """True for a counter-clockwise (outer) loop, False for a clockwise hole."""
        return _signed_area(self.polyline(64)) > 0

    def area(self) -> float:
        """Signed area in parameter space (positive for outer loops), from a fine polyline."""
        return _signed_area(self.polyline(512))


def _signed_area(poly: F64) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def winding_numbers(points: ArrayLike, polygons: Sequence[F64]) -> NDArray[np.int64]:
    """Sum of winding numbers of closed polygons around points (Sunday's crossing rule).

    points (m, 2); polygons: (k_i, 2) each, implicitly closed. Returns (m,) int; with outer
    loops counter-clockwise and holes clockwise, a point is in the region when it is > 0.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    total = np.zeros(len(pts), dtype=np.int64)
    for poly in polygons:
        a = poly
        b = np.roll(poly, -1, axis=0)
        chunk = max(1, 4_000_000 // max(len(a), 1))
        for s in range(0, len(pts), chunk):  # bounded memory; each chunk is one array op
            p = pts[s : s + chunk, None, :]
            ay, by = a[None, :, 1], b[None, :, 1]
            cross = (b[None, :, 0] - a[None, :, 0]) * (p[..., 1] - ay) - (
                p[..., 0] - a[None, :, 0]
            ) * (by - ay)
            up = (ay <= p[..., 1]) & (by > p[..., 1]) & (cross > 0)
            down = (ay > p[..., 1]) & (by <= p[..., 1]) & (cross < 0)
            total[s : s + chunk] += up.sum(axis=1) - down.sum(axis=1)
    return total


@dataclass(frozen=True)
class TrimmedSurface:
    """A surface and the trim loops that cut it (empty: the whole domain)."""

    surface: NurbsSurface
    loops: tuple[TrimLoop, ...] = ()

    def contains(self, u: ArrayLike, v: ArrayLike, per_piece: int = 256) -> NDArray[np.bool_]:
        """Whether parameter points are inside the trimmed region, (n,) bool."""
        uu = np.asarray(u, dtype=np.float64).ravel()
        vv = np.asarray(v, dtype=np.float64).ravel()
        (a0, a1), (b0, b1) = self.surface.domain
        inside = (uu >= a0) & (uu <= a1) & (vv >= b0) & (vv <= b1)
        if not self.loops:
            return inside
        polys = [lp.polyline(per_piece) for lp in self.loops]
        return inside & (winding_numbers(np.stack([uu, vv], -1), polys) > 0)


# --------------------------------------------------------------------------------------------
# Trimmed tessellation
# --------------------------------------------------------------------------------------------
class _Boundary:
    """Adaptive samples of all loops: per piece a sorted array of fractions."""

    def __init__(self, ts: TrimmedSurface, scale: F64) -> None:
        self.ts = ts
        self.scale = scale
        (a0, a1), (b0, b1) = ts.surface.domain
        self.lo = np.array([a0, b0])
        self.hi = np.array([a1, b1])
        self.pieces = [p for lp in ts.loops for p in lp.pieces]
        self.loop_of = [li for li, lp in enumerate(ts.loops) for _ in lp.pieces]
        self.fracs = [_piece_breaks(p) for p in self.pieces]

    def uv(self, k: int, t: F64) -> F64:
        return np.clip(_piece_eval(self.pieces[k], t), self.lo, self.hi)

    def refine(self, tol: float, max_len: float) -> None:
        """Bisect segments until the 3-D chord error <= tol and scaled length <= max_len."""
        srf = self.ts.surface
        for k in range(len(self.pieces)):
            f = self.fracs[k]
            for _ in range(40):
                a, b = f[:-1], f[1:]
                q = np.stack([a + (b - a) * s for s in (0.25, 0.5, 0.75)], 1)  # (n, 3)
                uv_ab = self.uv(k, np.concatenate([a, b]))
                pa, pb = np.split(srf.evaluate(uv_ab[:, 0], uv_ab[:, 1]), 2)
                uvq = self.uv(k, q.ravel())
                pq = srf.evaluate(uvq[:, 0], uvq[:, 1]).reshape(len(a), 3, -1)
                s3 = np.array([0.25, 0.5, 0.75])[None, :, None]
                lin = pa[:, None] + s3 * (pb - pa)[:, None]
                err = np.linalg.norm(pq - lin, axis=-1).max(axis=1)
                ua, ub = np.split(uv_ab, 2)
                ln = np.linalg.norm((ub - ua) * self.scale, axis=1)
                bad = ((err > tol) | (ln > max_len)) & (b - a > 1e-12)
                if not np.any(bad):
                    break
                f = np.sort(np.concatenate([f, 0.5 * (a[bad] + b[bad])]))
            self.fracs[k] = f

    def split(self, piece: NDArray[np.int64], seg: NDArray[np.int64]) -> None:
        for k in np.unique(piece):
            s = np.unique(seg[piece == k])
            f = self.fracs[k]
            self.fracs[k] = np.sort(np.concatenate([f, 0.5 * (f[s] + f[s + 1])]))

    def points(self) -> tuple[F64, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """(uv (n, 2), segments (n, 2) as vertex pairs, piece of each seg, index within piece)."""
        uvs, piece, local = [], [], []
        for k, f in enumerate(self.fracs):
            uvs.append(self.uv(k, f[:-1]))  # the end is the next piece's start
            piece.append(np.full(len(f) - 1, k))
            local.append(np.arange(len(f) - 1))
        uv = np.concatenate(uvs)
        pc = np.concatenate(piece)
        lc = np.concatenate(local)
        # Segments close each loop: the last point of a loop connects to its first.
        loop = np.asarray(self.loop_of)[pc]
        nxt = np.arange(len(uv)) + 1
        ids, first = np.unique(loop, return_index=True)
        last = np.r_[loop[1:] != loop[:-1], True]
        nxt[last] = first[np.searchsorted(ids, loop[last])]
        return uv, np.stack([np.arange(len(uv)), nxt], 1), pc, lc

    def loops_polylines(self, uv: F64) -> list[F64]:
        pc = np.concatenate([np.full(len(f) - 1, k) for k, f in enumerate(self.fracs)])
        loop = np.asarray(self.loop_of)[pc]
        return [uv[loop == li] for li in range(len(self.ts.loops))]


def _circumcentres(p: F64) -> tuple[F64, F64]:
    """Circumcentres (t, 2) and radii (t,) of triangles p (t, 3, 2)."""
    a, b, c = p[:, 0], p[:, 1], p[:, 2]
    d = 2.0 * (
        a[:, 0] * (b[:, 1] - c[:, 1])
        + b[:, 0] * (c[:, 1] - a[:, 1])
        + c[:, 0] * (a[:, 1] - b[:, 1])
    )
    a2, b2, c2 = (a * a).sum(1), (b * b).sum(1), (c * c).sum(1)
    d = np.where(np.abs(d) < 1e-300, 1e-300, d)
    ux = (a2 * (b[:, 1] - c[:, 1]) + b2 * (c[:, 1] - a[:, 1]) + c2 * (a[:, 1] - b[:, 1])) / d
    uy = (a2 * (c[:, 0] - b[:, 0]) + b2 * (a[:, 0] - c[:, 0]) + c2 * (b[:, 0] - a[:, 0])) / d
    cc = np.stack([ux, uy], -1)
    return cc, np.linalg.norm(cc - a, axis=1)


def min_angles(p: F64) -> F64:
    """Smallest interior angle (radians) of triangles p (t, 3, 2 or 3)."""
    e0 = p[:, 1] - p[:, 0]
    e1 = p[:, 2] - p[:, 1]
    e2 = p[:, 0] - p[:, 2]

    def ang(x: F64, y: F64) -> F64:
        c = -np.einsum("tx,tx->t", x, y) / np.maximum(
            np.linalg.norm(x, axis=1) * np.linalg.norm(y, axis=1), 1e-300
        )
        return np.arccos(np.clip(c, -1.0, 1.0))

    return np.minimum(np.minimum(ang(e0, e1), ang(e1, e2)), ang(e2, e0))


def _encroached(pts: F64, seg_a: F64, seg_b: F64) -> tuple[NDArray[np.bool_], NDArray[np.int64]]:
    """Which points lie inside the diametral circle of some segment, and the segment index."""
    mid = 0.5 * (seg_a + seg_b)
    rad = 0.5 * np.linalg.norm(seg_b - seg_a, axis=1)
    if len(pts) == 0:
        return np.zeros(0, bool), np.zeros(0, np.int64)
    tree = cKDTree(mid)
    k = min(8, len(mid))
    d, i = tree.query(pts, k=k)
    d, i = d.reshape(len(pts), k), i.reshape(len(pts), k)
    hit = d < rad[i] * (1.0 - 1e-9)
    any_hit = hit.any(axis=1)
    which = i[np.arange(len(pts)), np.argmax(hit, axis=1)]
    return any_hit, which


def _label_regions(
    dl: Delaunay,
    simp: NDArray[np.int64],
    skey: NDArray[np.int64],
    uv: F64,
    polys: list[F64],
) -> NDArray[np.bool_]:
    """Which Delaunay triangles lie in the trimmed region, (t,) bool.

    Triangles connected across edges that are not boundary segments form regions (sparse
    connected components); one winding-number test of a centroid per region labels it.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    t = len(simp)
    nb = dl.neighbors  # (t, 3): neighbour opposite vertex k, -1 on the hull
    opp = [(1, 2), (2, 0), (0, 1)]
    keys = np.stack(
        [np.minimum(simp[:, a], simp[:, b]) * len(uv) + np.maximum(simp[:, a], simp[:, b])
         for a, b in opp], 1
    )  # fmt: skip
    link = (nb >= 0) & ~np.isin(keys, skey)
    rows = np.repeat(np.arange(t), 3)[link.ravel()]
    cols = nb.ravel()[link.ravel()]
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(t, t))
    n_comp, lab = connected_components(g, directed=False)
    first = np.full(n_comp, t, dtype=np.int64)
    np.minimum.at(first, lab, np.arange(t))
    cen = uv[simp[first]].mean(axis=1)
    inside_comp = winding_numbers(cen, polys) > 0
    return np.asarray(inside_comp[lab])


class _ErrorCache:
    """Chordal errors of triangles by the coordinates of their corners (unchanged triangles
    keep their value from one refinement round to the next)."""

    def __init__(self, srf: NurbsSurface, k: int) -> None:
        self.srf, self.k = srf, k
        self.keys = np.zeros(0, np.uint64)
        self.vals = np.zeros(0)

    @staticmethod
    def _point_hash(uv: F64) -> NDArray[np.uint64]:
        bits = np.ascontiguousarray(uv).view(np.uint64)
        with np.errstate(over="ignore"):
            h = bits[:, 0] * np.uint64(0x9E3779B97F4A7C15) ^ bits[:, 1] * np.uint64(
                0xC2B2AE3D27D4EB4F
            )
            return h ^ (h >> np.uint64(29))

    def errors(self, uv: F64, pts: F64, tri: NDArray[np.int64]) -> F64:
        ph = self._point_hash(uv)
        with np.errstate(over="ignore"):
            key = ph[tri[:, 0]] + ph[tri[:, 1]] + ph[tri[:, 2]]  # order-free
        out = np.empty(len(tri))
        if len(self.keys):
            pos = np.clip(np.searchsorted(self.keys, key), 0, len(self.keys) - 1)
            hit = self.keys[pos] == key
            out[hit] = self.vals[pos[hit]]
        else:
            hit = np.zeros(len(tri), bool)
        miss = ~hit
        if np.any(miss):
            out[miss] = triangle_chordal_error(self.srf, uv, pts, tri[miss], self.k)
        order = np.argsort(key)
        self.keys, self.vals = key[order], out[order]
        return out


def tessellate_trimmed(
    ts: TrimmedSurface,
    tol: float,
    max_angle: float | None = None,
    min_angle: float = np.radians(20.0),
    max_iter: int = 60,
) -> Tessellation:
    """Tessellate a trimmed surface to chordal tolerance ``tol`` (see the module docstring).

    Returns a Tessellation whose ``chordal_error`` is measured on 12 x 12 barycentric samples
    per triangle and whose mesh has normals and (u, v) uvs. ``min_angle`` (radians) is the
    smallest triangle angle sought in the scaled parameter plane (Ruppert's bound makes 20
    degrees safe; smaller input angles between trim pieces may keep smaller ones there).
    """
    srf = ts.surface
    if srf.dim != 3:
        raise EnvshadeError(f"surfaces must be 3-D to tessellate, got dim {srf.dim}")
    if not ts.loops:
        from .tessellate import tessellate_surfaces

        return tessellate_surfaces([srf], tol, max_angle)
    us, vs = refine_grids([srf], tol, max_angle)[0]
    scale = np.array([(len(us) - 1) / (us[-1] - us[0]), (len(vs) - 1) / (vs[-1] - vs[0])])
    # Never coarser than the trims need: at least 8 grid spacings across the loops' extent.
    ext = np.ptp(np.concatenate([lp.polyline(64) for lp in ts.loops]), axis=0)
    scale = np.maximum(scale, 8.0 / np.maximum(ext, 1e-300))
    bnd = _Boundary(ts, scale)
    bnd.refine(0.9 * tol, 1.0)
    uu, vv = np.meshgrid(us, vs, indexing="ij")
    grid = np.stack([uu.ravel(), vv.ravel()], -1)
    target = 0.9 * tol
    cache = _ErrorCache(srf, 6)
    interior = np.zeros((0, 2))
    tri = np.zeros((0, 3), np.int64)
    allp = grid
    for it in range(max_iter):
        buv, segs, seg_piece, seg_local = bnd.points()
        polys = bnd.loops_polylines(buv)
        if it == 0:  # once: the grid points inside (later points are inserted inside)
            interior = grid[winding_numbers(grid, polys) > 0]
        sa, sb = buv[segs[:, 0]] * scale, buv[segs[:, 1]] * scale
        enc, which = _encroached(interior * scale, sa, sb)
        seglen = np.linalg.norm(sb - sa, axis=1)
        near = np.maximum(seglen, np.roll(seglen, 1))  # longest segment at each vertex (approx.)
        if len(interior):
            dist, nearest = cKDTree(buv * scale).query(interior * scale)
            enc |= dist < 0.3 * near[nearest]
        interior = interior[~enc]
        allp = np.concatenate([buv, interior])
        xy = allp * scale
        dl = Delaunay(xy)
        simp = dl.simplices.astype(np.int64)
        # Conformity: every boundary segment must be an edge of the triangulation.
        npt = len(allp)
        ed = np.sort(np.concatenate([simp[:, [0, 1]], simp[:, [1, 2]], simp[:, [2, 0]]]), axis=1)
        ekey = ed[:, 0] * npt + ed[:, 1]
        sk = np.sort(segs, axis=1)
        skey = sk[:, 0] * npt + sk[:, 1]
        missing = ~np.isin(skey, ekey)
        if np.any(missing):
            bnd.split(seg_piece[missing], seg_local[missing])
            continue
        inside_simp = _label_regions(dl, simp, skey, xy / scale, polys)
        tri = simp[inside_simp]
        # Orientation: counter-clockwise in (u, v).
        p = xy[tri]
        area = (p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1]) - (p[:, 2, 0] - p[:, 0, 0]) * (
            p[:, 1, 1] - p[:, 0, 1]
        )
        tri = np.where((area < 0)[:, None], tri[:, [0, 2, 1]], tri)
        tri = tri[np.abs(area) > 1e-14]
        # Quality and chordal error.
        pts3 = srf.evaluate(allp[:, 0], allp[:, 1])
        err = cache.errors(allp, pts3, tri)
        ang = min_angles(xy[tri])
        cc, rr = _circumcentres(xy[tri])
        small = rr < 1e-7 * float(np.max(scale * np.array([us[-1] - us[0], vs[-1] - vs[0]])))
        bad = (err > target) | (ang < min_angle)
        if max_angle is not None:
            bad |= _edge_normal_angles(srf.normals(allp[:, 0], allp[:, 1]), tri) > max_angle
        bad &= ~small
        if not np.any(bad):
            break
        cand = cc[bad]
        # Circumcentres outside the region or encroaching a segment split that segment instead.
        enc, which = _encroached(cand, sa, sb)
        inside = winding_numbers(cand / scale, polys) > 0
        split_seg = np.unique(which[enc | ~inside])  # nearest segment when none is encroached
        if len(split_seg):
            bnd.split(seg_piece[split_seg], seg_local[split_seg])
        ok = inside & ~enc
        new = cand[ok]
        if len(new):  # keep inserted points apart (half the local circumradius)
            r = rr[bad][ok]
            order = np.argsort(-r)
            new, r = new[order], r[order]
            # Of two candidates closer than half the larger circumradius, drop the one with
            # the smaller radius (it comes back in a later round if still needed).
            pairs = cKDTree(new).query_pairs(0.5 * float(r[0]), output_type="ndarray")
            if len(pairs):
                lo, hi = pairs.min(axis=1), pairs.max(axis=1)  # sorted: lo has the larger r
                close = np.linalg.norm(new[lo] - new[hi], axis=1) < 0.5 * r[lo]
                taken = np.ones(len(new), bool)
                taken[hi[close]] = False
            else:
                taken = np.ones(len(new), bool)
            interior = np.concatenate([interior, new[taken] / scale])
        if not len(new) and not len(split_seg):
            break
    pts3 = srf.evaluate(allp[:, 0], allp[:, 1])
    err = triangle_chordal_error(srf, allp, pts3, tri, 12) if len(tri) else np.zeros(1)
    used = np.unique(tri)
    remap = np.full(len(allp), -1, np.int64)
    remap[used] = np.arange(len(used))
    nrm = srf.normals(allp[used, 0], allp[used, 1])
    mesh = Mesh(pts3[used], remap[tri], normals=nrm, uvs=allp[used])
    nang = float(_edge_normal_angles(nrm, remap[tri]).max(initial=0.0))
    return Tessellation(mesh, float(err.max(initial=0.0)), nang, [(us, vs)])


def _edge_normal_angles(nrm: F64, tri: NDArray[np.int64]) -> F64:
    """Largest angle between the vertex normals at the ends of each triangle's edges, (t,)."""
    n = nrm[tri]
    c = np.minimum.reduce([np.einsum("tx,tx->t", n[:, i], n[:, (i + 1) % 3]) for i in range(3)])
    return np.arccos(np.clip(c, -1.0, 1.0))


def tessellate_all(
    surfaces: Sequence[TrimmedSurface | NurbsSurface],
    tol: float,
    max_angle: float | None = None,
) -> Tessellation:
    """Tessellate a model: untrimmed surfaces together (crack-free across shared edges, see
    :func:`~envshade.geom.tessellate.tessellate_surfaces`), trimmed ones one by one; one mesh.
    """
    items = [s if isinstance(s, TrimmedSurface) else TrimmedSurface(s) for s in surfaces]
    if not items:
        raise EnvshadeError("nothing to tessellate: no surfaces")
    plain = [t.surface for t in items if not t.loops]
    parts: list[Tessellation] = []
    if plain:
        from .tessellate import tessellate_surfaces

        parts.append(tessellate_surfaces(plain, tol, max_angle))
    parts += [tessellate_trimmed(t, tol, max_angle) for t in items if t.loops]
    if len(parts) == 1:
        return parts[0]
    verts, faces, nrms, uvs, grids = [], [], [], [], []
    base = 0
    for pt in parts:
        m = pt.mesh
        verts.append(m.vertices)
        faces.append(m.triangles() + base)
        nrms.append(m.normals if m.normals is not None else m.vertex_normals())
        uvs.append(m.uvs if m.uvs is not None else np.zeros((m.n_vertices, 2)))
        grids += pt.grids
        base += m.n_vertices
    mesh = Mesh(
        np.concatenate(verts), np.concatenate(faces), np.concatenate(nrms), np.concatenate(uvs)
    )
    return Tessellation(
        mesh,
        max(pt.chordal_error for pt in parts),
        max(pt.max_normal_angle for pt in parts),
        grids,
    )
