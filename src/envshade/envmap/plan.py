"""Resampling plans: every output texel as a fixed weighted sum of source texels.

A :class:`Plan` is a sparse stencil table, as OpenSubdiv's Far builds for subdivision: one CSR
matrix whose rows are output texels and whose columns are texels of the source's padded mip
(lat-long: rip) levels (:mod:`envshade.envmap.mips`), concatenated in a fixed order. The taps
depend only on the geometry -- source layout and shape, target layout and shape, rotation,
filter, antialias (a :data:`PlanKey`) -- so a plan is built once and applied to any data of
that shape: :meth:`Plan.apply` builds the levels it reads and does one sparse product.
:class:`PlanCache` keeps plans (least recently used dropped first, bounded in count and bytes);
:data:`PLANS` is the package's default, and a caller may own and pass its own.

Method (mip-mapped trilinear taps; Williams 1983)
    Output texel t is read at its centre direction d_t (turned by R^T when rotating) by
    seamless bilinear filtering of two adjacent levels around lambda = log2(s_t / sigma): s_t
    the output texel's edge (sqrt of its solid angle; a lat-long texel's longer side), sigma
    the source texel's edge at d_t (sqrt of the Jacobian). A lat-long source is filtered
    anisotropically: its texels are narrower in u by sin(theta), so the u-level is raised by
    round(lambda_u - max(lambda, 0)) on the rip-map. Upsampling (lambda <= 0) is bilinear.
    A lat-long row beyond the first (last) reaches the pole value linearly over half a texel.
    Masked sources (probes): taps without data get no weight and the rest are renormalised
    (normalised convolution), so the black surround is never blended in; a point with no tap
    holding data reads the nearest texel that has data.

Sub-samples
    Outputs under _SAMPLE_BUDGET samples in all that downsample average ss x ss sub-samples
    per texel (ss = max(4, ceil(1.5 sqrt(texel ratio))); 16 into the disc layouts, whose rim
    texels are stretched without bound), each trilinear at its own footprint (the longer edge
    of its sub-texel on the sphere), weighted by the target's Jacobian.

Symmetry (a reduction of the build and of the product)
    See :mod:`envshade.envmap.symmetry`: when both layouts share a group of symmetries that act
    on texels as index permutations, the plan holds the taps of representative output texels
    only, and :meth:`Plan.apply` multiplies the stacked images of the source under the group.

Power and memory: see :func:`envshade.envmap.convert.convert`. A plan stores 8 bytes (int32
column, float32 weight) per tap, at most 8 taps per output texel (two levels x four).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .layouts import Layout, Shape, get_layout
from .mips import Levels, compact_solid_angles, halvings

__all__ = [
    "Plan",
    "PlanCache",
    "PlanKey",
    "PLANS",
    "build_plan",
    "direction_plan",
    "resample",
    "rotation_matrix",
]

F32 = NDArray[np.float32]
I32 = NDArray[np.int32]
#: (source layout, source shape, target layout, target shape, rotation (9 floats) or None,
#: filter, antialias).
PlanKey = tuple[str, Shape, str, Shape, "tuple[float, ...] | None", str, bool]
#: Output texels whose taps are made at a time (the temporaries stay in the CPU caches).
_CHUNK = 1 << 14
_MAX_SUPERSAMPLE = 16
_SAMPLE_BUDGET = 1 << 19


class SourceGrid:
    """Where every level (a, b) of a source lies in the concatenation of its padded levels.

    Every level the source can have gets a level id (``ids[a, b]``, -1 where none) and a first
    row ``offset``; per id the tables hold 2^-a, 2^-b, the level's W and H (float32), its
    padded row and plane strides and first row (int32), so that taps of points on different
    levels are made in one pass, without grouping by level.
    """

    def __init__(self, layout: Layout, shape: Shape) -> None:
        self.layout, self.shape = layout, shape
        self.latlong = layout.name == "latlong"
        P, H, W = shape
        self.max_v = halvings(H) if self.latlong else min(halvings(H), halvings(W))
        self.max_u = halvings(W) if self.latlong else self.max_v
        if self.latlong:
            keys = [(a, b) for b in range(self.max_v + 1) for a in range(b, self.max_u + 1)]
        else:
            keys = [(a, a) for a in range(self.max_v + 1)]
        self.keys = keys
        self.ids = np.full((self.max_u + 1, self.max_v + 1), -1, np.int16)
        sizes = [(P, H >> b, W >> a) for a, b in keys]
        for i, (a, b) in enumerate(keys):
            self.ids[a, b] = i
        self.inv_a = np.array([1.0 / (1 << a) for a, _ in keys], np.float32)
        self.inv_b = np.array([1.0 / (1 << b) for _, b in keys], np.float32)
        self.width = np.array([w for _, _, w in sizes], np.float32)
        self.height = np.array([h for _, h, _ in sizes], np.float32)
        self.row = np.array([w + 2 for _, _, w in sizes], np.int32)
        self.plane = np.array([(h + 2) * (w + 2) for _, h, w in sizes], np.int32)
        lengths = [p * (h + 2) * (w + 2) for p, h, w in sizes]
        starts = np.cumsum([0] + lengths)
        if starts[-1] >= 2**31:
            raise ValueError("source too large for one resampling plan (2^31 texels)")
        self.offset = starts[:-1].astype(np.int32)
        self.total = int(starts[-1])

    def level_of(self, column: NDArray[np.integer]) -> NDArray[np.intp]:
        """Level id of plan columns (flat indices into the concatenated padded levels)."""
        return np.searchsorted(self.offset, column, side="right") - 1

    def bilinear(self, level: NDArray[np.int16], p: NDArray, x: F32, y: F32, scale: F32
                 ) -> tuple[I32, F32]:  # fmt: skip
        """Seamless bilinear taps (n, 4) and weights (n, 4), times ``scale`` (n,), of points at
        level-0 coordinates (x, y) on plane p, each read on its own level id ``level`` (n,)."""
        lev = level.astype(np.intp)
        xs = x * self.inv_a[lev] - np.float32(0.5)
        ys = y * self.inv_b[lev] - np.float32(0.5)
        x0 = np.clip(np.floor(xs), -1, self.width[lev] - 1)
        h_l = self.height[lev]
        y0 = np.clip(np.floor(ys), -1, h_l - 1)
        fx = np.clip(xs - x0, 0.0, 1.0)
        fy = np.clip(ys - y0, 0.0, 1.0)
        if self.latlong:  # towards the pole value over the half texel beyond the first row
            fy = np.where(y0 < 0, np.clip(2.0 * fy - 1.0, 0.0, 1.0), fy)
            fy = np.where(y0 >= h_l - 1, np.clip(2.0 * fy, 0.0, 1.0), fy)
        row = self.row[lev]
        base = (y0.astype(np.int32) + 1) * row + (x0.astype(np.int32) + 1) + self.offset[lev]
        if self.shape[0] > 1:
            base += np.asarray(p, np.int32) * self.plane[lev]
        idx = np.empty((len(base), 4), np.int32)
        idx[:, 0] = base
        idx[:, 1] = base + 1
        idx[:, 2] = base + row
        idx[:, 3] = idx[:, 2] + 1
        gx, gy = np.float32(1.0) - fx, (np.float32(1.0) - fy) * scale
        fy = fy * scale
        w = np.empty((len(base), 4), np.float32)
        w[:, 0], w[:, 1], w[:, 2], w[:, 3] = gx * gy, fx * gy, gx * fy, fx * fy
        return idx, w

    def nearest(self, p: NDArray, x: F32, y: F32) -> I32:
        """Column of the level-0 texel holding each point (the nearest one with data)."""
        P, H, W = self.shape
        i = np.clip(np.floor(x).astype(np.intp), 0, W - 1)
        j = np.clip(np.floor(y).astype(np.intp), 0, H - 1)
        texel = self.layout.nearest_valid(self.shape)[p, j + 1, i + 1]
        plane, rest = np.divmod(texel, H * W)
        row, col = np.divmod(rest, W)
        return (plane * ((H + 2) * (W + 2)) + (row + 1) * (W + 2) + col + 1).astype(np.int32)


class Validity:
    """1 where a plan column holds data, 0 where not (padded levels of a masked source)."""

    def __init__(self, grid: SourceGrid) -> None:
        ones = np.ones(grid.shape + (1,), np.float32)
        self.levels, self.grid = Levels(grid.layout, grid.shape, ones), grid
        self.flat = np.zeros(grid.total, np.float32)
        self.done: set[int] = set()

    def __call__(self, columns: I32) -> F32:
        for lev in np.unique(self.grid.level_of(columns)).tolist():
            if lev not in self.done:
                a, b = self.grid.keys[lev]
                pad = self.levels.padded(a, b)
                off = int(self.grid.offset[lev])
                self.flat[off : off + pad.size] = (pad.reshape(-1) > 0.5).astype(np.float32)
                self.done.add(lev)
        return self.flat[columns]


class Taps:
    """Makes the taps of one source (its grid, and the validity of a masked source)."""

    def __init__(self, layout: Layout, shape: Shape, max_u: int | None = None) -> None:
        self.grid = SourceGrid(layout, shape)
        self.max_u = self.grid.max_u if max_u is None else min(max_u, self.grid.max_u)
        self.validity = Validity(self.grid) if layout.masked else None
        self.used = np.zeros(len(self.grid.keys), bool)

    def used_levels(self) -> tuple[tuple[int, int], ...]:
        """The levels (a, b) that taps made so far read."""
        return tuple(self.grid.keys[i] for i in np.flatnonzero(self.used))

    def bilinear(self, level: NDArray[np.int16], p: NDArray, x: F32, y: F32, scale: F32
                 ) -> tuple[I32, F32]:  # fmt: skip
        """:meth:`SourceGrid.bilinear`, recording the levels read."""
        self.used |= np.bincount(level, minlength=len(self.used)) > 0
        return self.grid.bilinear(level, p, x, y, scale)

    def coords(self, dirs: F32, sizes: bool) -> tuple[NDArray, F32, F32, F32 | None, F32 | None]:
        """Source plane, texel coordinates (level 0) and, with ``sizes``, the source texel's
        edges sigma_v, sigma_u (radians; sigma_u only for lat-long) at unit directions (n, 3)."""
        layout, shape = self.grid.layout, self.grid.shape
        fast = layout.name in ("latlong", "cube")  # (their maps are exact in float32)
        d = dirs if fast else dirs.astype(np.float64)
        p, x, y = layout.dir_to_texel(d, shape)
        x, y = x.astype(np.float32), y.astype(np.float32)
        if not sizes:
            return p, x, y, None, None
        if self.grid.latlong:
            _, H, W = shape
            sig_v = np.full(len(d), np.pi / H, np.float32)
            ex, ey, ez = dirs[:, 0], dirs[:, 1], dirs[:, 2]
            rho = np.sqrt(ex * ex + ez * ez)
            sig_u = (rho / np.sqrt(rho * rho + ey * ey)) * np.float32(2.0 * np.pi / W)
            return p, x, y, sig_v, sig_u.astype(np.float32)
        jac = layout.jacobian(
            p, x if fast else x.astype(np.float64), y if fast else y.astype(np.float64), shape
        )
        return p, x, y, np.sqrt(np.maximum(jac, 0.0)).astype(np.float32), None

    def read(self, dirs: F32, filter: str, footprint: F32 | None) -> tuple[I32, F32]:
        """Columns and weights (n, k) of the source at unit directions (n, 3): k = 1
        (nearest), 4 (bilinear: no ``footprint``) or 8 (trilinear at footprint edges (n,))."""
        p, x, y, sig_v, sig_u = self.coords(dirs, footprint is not None)
        if filter == "nearest":
            self.used[0] = True
            return self.grid.nearest(p, x, y)[:, None], np.ones((len(p), 1), np.float32)
        if footprint is None or sig_v is None:
            lev0 = np.zeros(len(p), np.int16)
            idx, w = self.bilinear(lev0, p, x, y, np.ones(len(p), np.float32))
        else:
            idx, w = self.trilinear(p, x, y, footprint, sig_v, sig_u)
        self.normalise(idx, w, p, x, y)
        return idx, w

    def trilinear(self, p: NDArray, x: F32, y: F32, s_t: F32, sig_v: F32, sig_u: F32 | None
                  ) -> tuple[I32, F32]:  # fmt: skip
        """Taps (n, 8): the lower level's four, then the upper's (weight 0 where unused)."""
        grid = self.grid
        lam = np.log2(np.maximum(s_t / np.maximum(sig_v, 1e-30), 1e-30))
        lam0 = np.maximum(lam, 0.0)
        lo = np.floor(lam0)
        t = (lam0 - lo).astype(np.float32)
        b_lo = np.minimum(lo.astype(np.int32), grid.max_v)
        t[lo >= grid.max_v] = 0.0
        b_hi = np.minimum(b_lo + 1, grid.max_v)
        if sig_u is None:
            a_lo, a_hi = b_lo, b_hi
        else:
            lam_u = np.log2(np.maximum(s_t / np.maximum(sig_u, 1e-30), 1e-30))
            extra = np.maximum(np.rint(lam_u - lam0), 0).astype(np.int32)
            a_lo = np.minimum(b_lo + extra, self.max_u)
            a_hi = np.minimum(b_hi + extra, self.max_u)
        idx = np.empty((len(p), 8), np.int32)
        w = np.empty((len(p), 8), np.float32)
        idx[:, :4], w[:, :4] = self.bilinear(grid.ids[a_lo, b_lo], p, x, y, np.float32(1.0) - t)
        idx[:, 4:], w[:, 4:] = idx[:, :4], 0.0
        upper = np.flatnonzero(t > 0)
        if len(upper):
            lev = grid.ids[a_hi[upper], b_hi[upper]]
            idx[upper, 4:], w[upper, 4:] = self.bilinear(
                lev, p[upper], x[upper], y[upper], t[upper]
            )
        return idx, w

    def normalise(self, idx: I32, w: F32, p: NDArray, x: F32, y: F32) -> None:
        """Normalised convolution for a masked source, in place (see the module docstring)."""
        if self.validity is None:
            return
        w *= self.validity(idx)
        total = np.einsum("nk->n", w)  # (w.sum(axis=1) is slow along a short axis)
        good = total > 1e-6
        w /= np.where(good, total, np.float32(1.0))[:, None]
        bad = np.flatnonzero(~good)
        if len(bad):
            w[bad] = 0.0
            w[bad, 0] = 1.0
            idx[bad, 0] = self.grid.nearest(p[bad], x[bad], y[bad])
            self.used[0] = True


# -- the target's texels ------------------------------------------------------------------------
def target_directions(layout: Layout, shape: Shape, rows: NDArray | None) -> F32:
    """Unit directions (n, 3) float32 of the target's texel centres (only ``rows`` if given)."""
    if layout.name not in ("latlong", "cube"):
        d = layout.texel_directions(shape).reshape(-1, 3)
        return (d if rows is None else d[rows]).astype(np.float32)
    P, H, W = shape
    flat = np.arange(P * H * W) if rows is None else np.asarray(rows)
    plane, rest = np.divmod(flat, H * W)
    j, i = np.divmod(rest, W)
    x, y = i.astype(np.float32) + np.float32(0.5), j.astype(np.float32) + np.float32(0.5)
    return layout.texel_to_dir(plane, x, y, shape)[0].astype(np.float32, copy=False)


def target_footprints(layout: Layout, shape: Shape, rows: NDArray | None) -> F32:
    """Edge (radians) of each target texel: sqrt(solid angle); lat-long: its longer side."""
    P, H, W = shape
    if layout.name == "latlong":
        theta = (np.arange(H) + 0.5) * (np.pi / H)
        side = np.maximum(np.pi / H, (2.0 * np.pi / W) * np.sin(theta)).astype(np.float32)
        return np.repeat(side, W) if rows is None else side[np.asarray(rows) // W]
    edge = np.sqrt(compact_solid_angles(layout, shape)).astype(np.float32).reshape(-1)
    if layout.name == "cube":
        return np.tile(edge, 6) if rows is None else edge[np.asarray(rows) % (H * W)]
    return edge if rows is None else edge[rows]


def supersampling(src: Layout, src_shape: Shape, dst: Layout, dst_shape: Shape, n_dst: int) -> int:
    """Sub-samples per output texel edge (module docstring), within _SAMPLE_BUDGET in all."""
    n_src = float(np.count_nonzero(src.valid(src_shape)))
    want = max(4, math.ceil(1.5 * math.sqrt(n_src / max(n_dst, 1)))) if n_src > n_dst else 1
    if dst.masked:
        want = 16
    cap = int(math.sqrt(_SAMPLE_BUDGET / max(n_dst, 1)))
    return max(1, min(want, cap, _MAX_SUPERSAMPLE))


def _subsampled_taps(taps: Taps, dst: Layout, dst_shape: Shape, rows: NDArray | None, ss: int,
                     rotation: NDArray | None, filter: str) -> tuple[I32, F32]:  # fmt: skip
    """Taps (n, 8 ss^2) averaging ss x ss sub-samples of each output texel (Jacobian-weighted)."""
    p3, x3, y3 = dst.centres(dst_shape)
    p, xc, yc = p3.reshape(-1), x3.reshape(-1), y3.reshape(-1)
    if rows is not None:
        p, xc, yc = p[rows], xc[rows], yc[rows]
    parts_i, parts_w = [], []
    total = np.zeros(len(xc))
    h = 1.0 / ss
    for oy in (np.arange(ss) + 0.5) * h - 0.5:
        for ox in (np.arange(ss) + 0.5) * h - 0.5:
            xq, yq = xc + ox, yc + oy
            d, ok = dst.texel_to_dir(p, xq, yq, dst_shape)
            jac = dst.jacobian(p, xq, yq, dst_shape) * ok
            # the sub-sample's footprint: the longer of its two edges on the sphere
            ex = np.linalg.norm(dst.texel_to_dir(p, xq + h, yq, dst_shape)[0] - d, axis=-1)
            ey = np.linalg.norm(dst.texel_to_dir(p, xq, yq + h, dst_shape)[0] - d, axis=-1)
            i_q, w_q = taps.read(_turn(d.astype(np.float32), rotation), filter,
                                 np.maximum(ex, ey).astype(np.float32))  # fmt: skip
            parts_i.append(i_q)
            parts_w.append(w_q.astype(np.float64) * jac[:, None])
            total += jac
    idx, w64 = np.concatenate(parts_i, axis=1), np.concatenate(parts_w, axis=1)
    empty = total <= 0
    w = (w64 / np.where(empty, 1.0, total)[:, None]).astype(np.float32)
    if empty.any():  # (no sub-sample inside: the texel centre alone)
        sub = np.flatnonzero(empty) if rows is None else np.asarray(rows)[empty]
        d = _turn(target_directions(dst, dst_shape, sub), rotation)
        i_c, w_c = taps.read(d, filter, target_footprints(dst, dst_shape, sub))
        where = np.flatnonzero(empty)
        w[where] = 0.0
        idx[where, : i_c.shape[1]], w[where, : i_c.shape[1]] = i_c, w_c
    return idx, w


def _turn(dirs: F32, rotation: NDArray | None) -> F32:
    """R^T d for row vectors d (n, 3): d R (einsum, not a multithreaded BLAS call)."""
    if rotation is None:
        return dirs
    return np.einsum("nk,kj->nj", dirs, rotation.astype(np.float32))


# -- plans ------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Plan:
    """One resampling as a sparse stencil table (see the module docstring).

    matrix : (n_rows, grid.total) float32 CSR over the concatenated padded source levels.
    levels : the levels (a, b) its columns read.  rows : the output texel of each matrix row
    (None: all, in order).  n_dst : output texels.  images : the symmetric reduction (None, or
    see :class:`envshade.envmap.symmetry.Images`).
    """

    key: PlanKey
    matrix: sp.csr_matrix
    levels: tuple[tuple[int, int], ...]
    rows: NDArray[np.intp] | None
    n_dst: int
    images: object | None = None

    @property
    def nbytes(self) -> int:
        m = self.matrix
        extra = 0 if self.rows is None else self.rows.nbytes
        extra += getattr(self.images, "nbytes", 0)
        return int(m.data.nbytes + m.indices.nbytes + m.indptr.nbytes + extra)

    def source_store(self, data: F32) -> F32:
        """The padded source levels the plan reads, as (grid.total, C) float32 (rows of
        levels it does not read are left unset)."""
        layout, shape = get_layout(self.key[0]), self.key[1]
        grid = SourceGrid(layout, shape)
        C = data.shape[-1]
        levels = Levels(layout, shape, data.reshape(shape + (C,)))
        store = np.empty((grid.total, C), np.float32)
        for a, b in self.levels:
            lev = int(grid.ids[a, b])
            P, H, W = levels.level_shape(a, b)
            off = int(grid.offset[lev])
            levels.padded(
                a, b, store[off : off + P * (H + 2) * (W + 2)].reshape(P, H + 2, W + 2, C)
            )
        return store

    def apply(self, data: F32) -> F32:
        """The source texels ``data`` (source array shape, C channels) resampled: (n_dst, C)
        float32 (zeros at output texels outside ``rows``)."""
        data = np.asarray(data, np.float32)
        store = self.source_store(data)
        if self.images is not None:
            return self.images.apply(self.matrix, store, self.n_dst)  # type: ignore[attr-defined]
        values = np.asarray(self.matrix @ store, np.float32)
        if self.rows is None:
            return values
        out = np.zeros((self.n_dst, data.shape[-1]), np.float32)
        out[self.rows] = values
        return out


def _matrix(idx: I32, w: F32, n_columns: int) -> sp.csr_matrix:
    n, k = idx.shape
    if n * k >= 2**31:
        raise ValueError("conversion too large for one resampling plan (2^31 taps)")
    m = sp.csr_matrix((w.reshape(-1), idx.reshape(-1), np.arange(n + 1, dtype=np.int32) * k),
                      shape=(n, n_columns))  # fmt: skip
    m.eliminate_zeros()
    return m


def build_plan(key: PlanKey) -> Plan:
    """The plan of ``key`` (the method in the module docstring)."""
    from .symmetry import symmetric_plan

    plan = symmetric_plan(key)
    if plan is not None:
        return plan
    src_name, src_shape, dst_name, dst_shape, rotation, filter, antialias = key
    src, dst = get_layout(src_name), get_layout(dst_name)
    taps = Taps(src, src_shape)
    rot = None if rotation is None else np.asarray(rotation, np.float64).reshape(3, 3)
    rows = np.flatnonzero(dst.valid(dst_shape)) if dst.masked else None
    n_rows = int(np.prod(dst_shape)) if rows is None else len(rows)
    ss = supersampling(src, src_shape, dst, dst_shape, n_rows) if antialias else 1
    if ss > 1:
        idx, w = _subsampled_taps(taps, dst, dst_shape, rows, ss, rot, filter)
    else:
        k = 1 if filter == "nearest" else (8 if antialias else 4)
        idx, w = np.empty((n_rows, k), np.int32), np.empty((n_rows, k), np.float32)
        for c0 in range(0, n_rows, _CHUNK):
            part = np.arange(c0, min(c0 + _CHUNK, n_rows))
            texels = part if rows is None else rows[part]
            d = _turn(target_directions(dst, dst_shape, texels), rot)
            foot = target_footprints(dst, dst_shape, texels) if antialias else None
            idx[part], w[part] = taps.read(d, filter, foot)
    matrix = _matrix(idx, w, taps.grid.total)
    return Plan(key, matrix, taps.used_levels(), rows, int(np.prod(dst_shape)))


def direction_plan(layout: Layout, shape: Shape, dirs: NDArray, filter: str) -> Plan:
    """A plan that samples a map at arbitrary directions (n, 3): seamless bilinear at level 0
    (``nearest``: the texel holding each direction). Not cached."""
    taps = Taps(layout, shape)
    d = np.asarray(dirs, np.float32).reshape(-1, 3)
    idx = np.empty((len(d), 1 if filter == "nearest" else 4), np.int32)
    w = np.empty(idx.shape, np.float32)
    for c0 in range(0, len(d), _CHUNK):
        part = slice(c0, c0 + _CHUNK)
        idx[part], w[part] = taps.read(d[part], filter, None)
    key: PlanKey = (layout.name, shape, "directions", (1, len(d), 1), None, filter, False)
    return Plan(key, _matrix(idx, w, taps.grid.total), taps.used_levels(), None, len(d))


class PlanCache:
    """Plans by key, least recently used dropped first: at most ``max_plans`` and
    ``max_bytes`` in all (the last plan is kept whatever its size). Thread-safe."""

    def __init__(self, max_plans: int = 8, max_bytes: int = 1 << 30) -> None:
        self.max_plans, self.max_bytes = max_plans, max_bytes
        self._plans: OrderedDict[PlanKey, Plan] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._plans)

    def __contains__(self, key: object) -> bool:
        return key in self._plans

    def get(self, key: PlanKey) -> Plan:
        """The plan of ``key``, built (and kept) on a miss."""
        with self._lock:
            plan = self._plans.get(key)
            if plan is not None:
                self._plans.move_to_end(key)
                return plan
        plan = build_plan(key)
        with self._lock:
            self._plans[key] = plan
            total = sum(p.nbytes for p in self._plans.values())
            while len(self._plans) > 1 and (
                len(self._plans) > self.max_plans or total > self.max_bytes
            ):
                total -= self._plans.popitem(last=False)[1].nbytes
        return plan

    def clear(self) -> None:
        """Forget every plan."""
        with self._lock:
            self._plans.clear()


#: The package's default plan cache (``convert(..., plans=...)`` takes another).
PLANS = PlanCache()


# -- resampling with the power kept -------------------------------------------------------------
#: Largest correction of the final power scale (beyond it the scale is not applied).
_MAX_POWER_SCALE = 0.1
#: Rows of a map summed at a time in float32 for its mean radiance (then added in float64).
_MEAN_ROWS = 64


def rotation_matrix(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> NDArray[np.float64]:
    """R = R_y(yaw) R_x(pitch) R_z(roll), radians, right-handed: yaw turns about +Y (up),
    pitch about +X (right), roll about +Z; a direction d moves to R d."""
    cy, sy, cp, sp_, cr, sr = (f(a) for a in (yaw, pitch, roll) for f in (math.cos, math.sin))
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp_], [0, sp_, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def rotation_key(rotation: object) -> tuple[float, ...] | None:
    """A rotation (3x3 orthonormal, or (yaw, pitch, roll) radians) as 9 floats; None for the
    identity or None."""
    if rotation is None:
        return None
    r = np.asarray(rotation, dtype=np.float64)
    if r.shape == (3,):
        r = rotation_matrix(*r)
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6):
        raise ValueError("rotation must be a 3x3 orthonormal matrix or (yaw, pitch, roll)")
    if np.allclose(r, np.eye(3), atol=1e-15):
        return None
    return tuple(float(v) for v in r.ravel())


def mean_radiance(layout: Layout, shape: Shape, data: F32) -> NDArray[np.float64]:
    """sum(omega L) / sum(omega) per channel, (C,) float64 (blocks of rows in float32)."""
    P, H, W = shape
    texels = np.asarray(data).reshape(P, H, W, -1)
    w = np.broadcast_to(compact_solid_angles(layout, shape), shape).astype(np.float32)
    total = np.zeros(texels.shape[-1])
    for r0 in range(0, H, _MEAN_ROWS):
        rs = slice(r0, r0 + _MEAN_ROWS)
        total += np.einsum("phw,phwc->c", w[:, rs], texels[:, rs]).astype(np.float64)
    return total / float(layout.solid_angles(shape).sum())


def resample(src: Layout, src_shape: Shape, data: F32, dst: Layout, dst_shape: Shape, *,
             rotation: tuple[float, ...] | None = None, filter: str = "bilinear",
             antialias: bool = True, plans: PlanCache | None = None) -> F32:  # fmt: skip
    """``data`` (source array shape, C) resampled to (n_dst, C) through the cached plan; with
    ``antialias``, each channel scaled so that the solid-angle-weighted mean radiance is the
    source's (skipped beyond a 10 % correction: signed or near-zero data)."""
    key: PlanKey = (src.name, src_shape, dst.name, dst_shape, rotation, filter, antialias)
    out = (PLANS if plans is None else plans).get(key).apply(data)
    if antialias:
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = mean_radiance(src, src_shape, data) / mean_radiance(dst, dst_shape, out)
        ok = np.isfinite(scale) & (np.abs(scale - 1.0) < _MAX_POWER_SCALE)
        if ok.any():
            out *= np.where(ok, scale, 1.0).astype(np.float32)
    return out
