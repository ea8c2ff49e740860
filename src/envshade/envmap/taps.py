"""The taps of a resampling: where each output texel reads the source's padded levels.

Method (mip-mapped trilinear taps; Williams 1983)
    Output texel t is read at its centre direction d_t (turned by R^T when rotating) by
    seamless bilinear filtering of two adjacent levels around lambda = log2(s_t / sigma): s_t
    the output texel's edge (sqrt of its solid angle; a lat-long texel's longer side), sigma
    the source texel's edge at d_t (sqrt of the Jacobian). A lat-long source is filtered
    anisotropically: its texels are narrower in u by sin(theta), so the u-level is raised by
    round(lambda_u - max(lambda, 0)) on the rip-map (:mod:`envshade.envmap.mips`). Upsampling
    (lambda <= 0) is bilinear. A lat-long row beyond the first (last) reaches the pole value
    linearly over half a texel. Masked sources (probes): taps without data get no weight and
    the rest are renormalised (normalised convolution), so the black surround is never blended
    in; a point with no tap holding data reads the nearest texel that has data.

Sub-samples
    Outputs under _SAMPLE_BUDGET samples in all that downsample average ss x ss sub-samples
    per texel (ss = max(4, ceil(1.5 sqrt(texel ratio))); 16 into the disc layouts, whose rim
    texels are stretched without bound), each trilinear at its own footprint (the longer edge
    of its sub-texel on the sphere), weighted by the target's Jacobian.

Taps are int32 columns into the concatenation of every padded level the source can have
(:class:`SourceGrid`) with float32 weights: 1 (nearest), 4 (bilinear) or 8 (trilinear) per
sample; geometry in float32 for lat-long and cube maps (exact enough), float64 for the rest.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..threads import run_parts, split
from .layouts import Layout, Shape
from .mips import Levels, compact_solid_angles, halvings

__all__ = ["SourceGrid", "Taps", "centre_taps", "stencil_matrix", "supersampling",
           "subsampled_taps", "target_directions", "target_footprints", "turn"]  # fmt: skip

F32 = NDArray[np.float32]
I32 = NDArray[np.int32]
#: Output texels whose taps are made at a time (the temporaries stay in the CPU caches).
CHUNK = 1 << 14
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
            keys = [(a, b) for b in range(self.max_v + 1) for a in range(self.max_u + 1)]
        else:
            keys = [(a, a) for a in range(self.max_v + 1)]
        self.keys = keys
        self.ids = np.full((self.max_u + 1, self.max_v + 1), -1, np.int16)
        self.ids[tuple(np.array(keys).T)] = np.arange(len(keys))
        sizes = [(P, H >> b, W >> a) for a, b in keys]
        self.inv_a, self.inv_b = (np.array([0.5 ** k[i] for k in keys], np.float32) for i in (0, 1))
        self.width, self.height = (np.array([s[i] for s in sizes], np.float32) for i in (2, 1))
        self.row = np.array([w + 2 for _, _, w in sizes], np.int32)
        self.plane = np.array([(h + 2) * (w + 2) for _, h, w in sizes], np.int32)
        lengths = [p * (h + 2) * (w + 2) for p, h, w in sizes]
        starts = np.cumsum([0] + lengths)
        if starts[-1] >= 2**31:
            raise ValueError("source too large for one resampling plan (2^31 texels)")
        self.offset = starts[:-1].astype(np.int32)
        self.total = int(starts[-1])
        self.first_row = np.cumsum([0] + [h + 2 for _, h, _ in sizes])  # (a table of rows)

    def bilinear(self, level: NDArray[np.int16], p: NDArray, x: F32, y: F32, scale: F32,
                 hits: NDArray[np.bool_]) -> tuple[I32, F32]:  # fmt: skip
        """Seamless bilinear taps (n, 4) and weights (n, 4), times ``scale`` (n,), of points at
        level-0 coordinates (x, y) on plane p, each read on its own level id ``level`` (n,);
        the padded rows read are set in ``hits`` (first_row[-1],)."""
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
        row, y0 = self.row[lev], y0.astype(np.int32) + 1
        hits[y0 + self.first_row[lev]] = hits[y0 + self.first_row[lev] + 1] = True
        base = y0 * row + (x0.astype(np.int32) + 1) + self.offset[lev]
        if self.shape[0] > 1:
            base += np.asarray(p, np.int32) * self.plane[lev]
        idx = np.empty((len(base), 4), np.int32)
        idx[:, 0], idx[:, 1], idx[:, 2] = base, base + 1, base + row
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
        if self.layout.masked:  # (its table of nearest texels with data: a distance transform)
            p, rest = np.divmod(self.layout.nearest_valid(self.shape)[p, j + 1, i + 1], H * W)
            j, i = np.divmod(rest, W)
        return (p * ((H + 2) * (W + 2)) + (j + 1) * (W + 2) + i + 1).astype(np.int32)


class Taps:
    """Makes the taps of one source (its grid, and the validity of a masked source)."""

    def __init__(self, layout: Layout, shape: Shape, max_u: int | None = None) -> None:
        self.grid = SourceGrid(layout, shape)
        self.max_u = self.grid.max_u if max_u is None else min(max_u, self.grid.max_u)
        #: (grid.total,) float32 for a masked source: 1 where a column holds data, 0 where not
        #: (the padded levels of its validity; every level: masked sources are probes, small).
        self.validity: F32 | None = None
        if layout.masked:
            ones = Levels(layout, shape, np.ones(shape + (1,), np.float32))
            parts = [ones.padded(a, b).reshape(-1) > 0.5 for a, b in self.grid.keys]
            self.validity = np.concatenate(parts).astype(np.float32)
        self.hits = np.zeros(int(self.grid.first_row[-1]), bool)  # (threads only set True)

    def reads(self) -> dict[tuple[int, int], NDArray[np.bool_]]:
        """The levels (a, b) that taps made so far read, each with its padded rows read."""
        rows = np.split(self.hits, self.grid.first_row[1:-1])
        return {key: hit for key, hit in zip(self.grid.keys, rows, strict=True) if hit.any()}

    def bilinear(self, level: NDArray[np.int16], p: NDArray, x: F32, y: F32, scale: F32
                 ) -> tuple[I32, F32]:  # fmt: skip
        """:meth:`SourceGrid.bilinear`, recording the rows read."""
        return self.grid.bilinear(level, p, x, y, scale, self.hits)

    def coords(self, dirs: F32, sizes: bool) -> tuple[NDArray, F32, F32, F32 | None, F32 | None]:
        """Source plane, texel coordinates (level 0) and, with ``sizes``, the source texel's
        edges sigma_v, sigma_u (radians; sigma_u only for lat-long) at unit directions (n, 3)."""
        layout, shape = self.grid.layout, self.grid.shape
        fast = layout.name in ("latlong", "cube")  # (their maps are exact in float32)
        p, x, y = layout.dir_to_texel(dirs if fast else dirs.astype(np.float64), shape)
        sig_v = sig_u = None
        if sizes and self.grid.latlong:
            _, H, W = shape
            sig_v = np.full(len(dirs), np.pi / H, np.float32)
            ex, ey, ez = dirs[:, 0], dirs[:, 1], dirs[:, 2]
            rho = np.sqrt(ex * ex + ez * ez)
            sig_u = ((rho / np.sqrt(rho * rho + ey * ey)) * (2.0 * np.pi / W)).astype(np.float32)
        elif sizes:
            sig_v = np.sqrt(np.maximum(layout.jacobian(p, x, y, shape), 0.0)).astype(np.float32)
        return p, x.astype(np.float32), y.astype(np.float32), sig_v, sig_u

    def read(self, dirs: F32, filter: str, footprint: F32 | None) -> tuple[I32, F32]:
        """Columns and weights (n, k) of the source at unit directions (n, 3): k = 1
        (nearest), 4 (bilinear: no ``footprint``) or 8 (trilinear at footprint edges (n,))."""
        p, x, y, sig_v, sig_u = self.coords(dirs, footprint is not None)
        if filter == "nearest":
            self.hits[0] = True  # (level 0)
            return self.grid.nearest(p, x, y)[:, None], np.ones((len(p), 1), np.float32)
        if footprint is None or sig_v is None:
            idx, w = self.bilinear(np.zeros(len(p), np.int16), p, x, y, np.ones(len(p), np.float32))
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
        up = np.flatnonzero(t > 0)  # (the texels that read the upper level too)
        if len(up):
            lev = grid.ids[a_hi[up], b_hi[up]]
            idx[up, 4:], w[up, 4:] = self.bilinear(lev, p[up], x[up], y[up], t[up])
        return idx, w

    def normalise(self, idx: I32, w: F32, p: NDArray, x: F32, y: F32) -> None:
        """Normalised convolution for a masked source, in place (see the module docstring)."""
        if self.validity is None:
            return
        w *= self.validity[idx]
        total = np.einsum("nk->n", w)  # (w.sum(axis=1) is slow along a short axis)
        good = total > 1e-6
        w /= np.where(good, total, np.float32(1.0))[:, None]
        bad = np.flatnonzero(~good)
        if len(bad):
            w[bad] = 0.0
            w[bad, 0] = 1.0
            idx[bad, 0] = self.grid.nearest(p[bad], x[bad], y[bad])
            self.hits[0] = True  # (level 0)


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
    omega = compact_solid_angles(layout, shape).reshape(-1)
    if layout.name == "cube":
        omega = np.tile(omega, 6) if rows is None else omega[np.asarray(rows) % (H * W)]
    elif rows is not None:
        omega = omega[rows]
    return np.sqrt(omega).astype(np.float32)


def centre_taps(taps: Taps, dst: Layout, dst_shape: Shape, texels: NDArray,
                rotation: NDArray | None, filter: str, antialias: bool
                ) -> tuple[I32, F32]:  # fmt: skip
    """Taps (n, k) of the output texels ``texels`` (flat indices, n) read at their centres,
    CHUNK at a time: k = 1 (nearest), 4 (bilinear) or 8 (``antialias``: trilinear at their
    footprints)."""
    k = 1 if filter == "nearest" else (8 if antialias else 4)
    idx, w = np.empty((len(texels), k), np.int32), np.empty((len(texels), k), np.float32)
    starts = range(0, len(texels), CHUNK)

    def make(some: slice) -> None:
        for c0 in starts[some]:
            part = texels[c0 : c0 + CHUNK]
            d = turn(target_directions(dst, dst_shape, part), rotation)
            foot = target_footprints(dst, dst_shape, part) if antialias else None
            idx[c0 : c0 + CHUNK], w[c0 : c0 + CHUNK] = taps.read(d, filter, foot)

    run_parts(make, split(len(starts)))
    return idx, w


def supersampling(src: Layout, src_shape: Shape, dst: Layout, dst_shape: Shape, n_dst: int) -> int:
    """Sub-samples per output texel edge (module docstring), within _SAMPLE_BUDGET in all."""
    n_src = float(np.count_nonzero(src.valid(src_shape)) if src.masked else np.prod(src_shape))
    want = max(4, math.ceil(1.5 * math.sqrt(n_src / max(n_dst, 1)))) if n_src > n_dst else 1
    want = 16 if dst.masked else want
    cap = int(math.sqrt(_SAMPLE_BUDGET / max(n_dst, 1)))
    return max(1, min(want, cap, _MAX_SUPERSAMPLE))


def subsampled_taps(taps: Taps, dst: Layout, dst_shape: Shape, rows: NDArray | None, ss: int,
                     rotation: NDArray | None, filter: str) -> tuple[I32, F32]:  # fmt: skip
    """Taps (n, 8 ss^2) averaging ss x ss sub-samples of each output texel (Jacobian-weighted)."""
    p3, x3, y3 = dst.centres(dst_shape)
    p, xc, yc = p3.reshape(-1), x3.reshape(-1), y3.reshape(-1)
    if rows is not None:
        p, xc, yc = p[rows], xc[rows], yc[rows]
    parts_i, parts_w, total, h = [], [], np.zeros(len(xc)), 1.0 / ss
    for oy in (np.arange(ss) + 0.5) * h - 0.5:
        for ox in (np.arange(ss) + 0.5) * h - 0.5:
            xq, yq = xc + ox, yc + oy
            d, ok = dst.texel_to_dir(p, xq, yq, dst_shape)
            jac = dst.jacobian(p, xq, yq, dst_shape) * ok
            # the sub-sample's footprint: the longer of its two edges on the sphere
            ex = np.linalg.norm(dst.texel_to_dir(p, xq + h, yq, dst_shape)[0] - d, axis=-1)
            ey = np.linalg.norm(dst.texel_to_dir(p, xq, yq + h, dst_shape)[0] - d, axis=-1)
            i_q, w_q = taps.read(turn(d.astype(np.float32), rotation), filter,
                                 np.maximum(ex, ey).astype(np.float32))  # fmt: skip
            parts_i.append(i_q)
            parts_w.append(w_q.astype(np.float64) * jac[:, None])
            total += jac
    idx, w64 = np.concatenate(parts_i, axis=1), np.concatenate(parts_w, axis=1)
    empty = total <= 0
    w = (w64 / np.where(empty, 1.0, total)[:, None]).astype(np.float32)
    if empty.any():  # (no sub-sample inside: the texel centre alone)
        sub = np.flatnonzero(empty) if rows is None else np.asarray(rows)[empty]
        i_c, w_c = centre_taps(taps, dst, dst_shape, sub, rotation, filter, True)
        where = np.flatnonzero(empty)
        w[where] = 0.0
        idx[where, : i_c.shape[1]], w[where, : i_c.shape[1]] = i_c, w_c
    return idx, w


def turn(dirs: F32, rotation: NDArray | None) -> F32:
    """R^T d for row vectors d (n, 3): d R (einsum, not a multithreaded BLAS call)."""
    if rotation is None:
        return dirs
    return np.einsum("nk,kj->nj", dirs, rotation.astype(np.float32))


def stencil_matrix(idx: I32, w: F32, n_columns: int) -> sp.csr_matrix:
    n, k = idx.shape
    if n * k >= 2**31:
        raise ValueError("conversion too large for one resampling plan (2^31 taps)")
    m = sp.csr_matrix((w.reshape(-1), idx.reshape(-1), np.arange(n + 1, dtype=np.int32) * k),
                      shape=(n, n_columns))  # fmt: skip
    m.eliminate_zeros()
    return m
