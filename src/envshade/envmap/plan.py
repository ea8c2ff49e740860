"""Resampling plans: every output texel as a fixed weighted sum of source texels.

A :class:`Plan` is a sparse stencil table, as OpenSubdiv's Far builds for subdivision: one CSR
matrix whose rows are output texels and whose columns are texels of the source's padded mip
(lat-long: rip) levels (:mod:`envshade.envmap.mips`), concatenated in a fixed order. The taps
depend only on the geometry -- source layout and shape, target layout and shape, rotation,
filter, antialias (a :data:`PlanKey`) -- so a plan is built once and applied to any data of
that shape: :meth:`Plan.apply` builds the levels it reads and does one sparse product.
:class:`PlanCache` keeps plans (least recently used dropped first, bounded in count and bytes);
:data:`PLANS` is the package's default, and a caller may own and pass its own.

The taps (mip-mapped trilinear reads, sub-samples for small outputs, normalised convolution
for probes) are made by :mod:`envshade.envmap.taps`. When both layouts share symmetries that act
on texels as index permutations, the plan holds the taps of representative output texels only
and :meth:`Plan.apply` multiplies the source's stacked images (:mod:`envshade.envmap.symmetry`).

Power: with ``antialias`` each channel is finally scaled so that the output's solid-angle-
weighted mean radiance equals the source's (total power sum(omega L) then matches to the
difference of the two layouts' solid-angle sums, under 1e-4); constant maps stay exact (the
white furnace: every output texel is a convex combination of source texels). The scale is
skipped beyond 10 % (the taps' own power error: bench/README.md). A plan stores 8 bytes (int32
column, float32 weight) per tap, at most 8 taps per output texel (two levels x four).
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..checks import as_array
from ..conventions import rotation_matrix
from ..errors import EnvshadeError
from . import symmetry
from . import taps as tp
from .layouts import Layout, Shape, get_layout
from .mips import Levels, compact_solid_angles, power_scale, rip_runs, scale_rows, weighted_mean

__all__ = ["Plan", "PlanCache", "PlanKey", "PLANS", "build_plan", "direction_plan", "resample",
           "rotation_matrix"]  # fmt: skip

F32 = NDArray[np.float32]
#: (source layout, source shape, target layout, target shape, rotation (9 floats) or None,
#: filter, antialias).
PlanKey = tuple[str, Shape, str, Shape, "tuple[float, ...] | None", str, bool]


# -- plans ------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Plan:
    """One resampling as a sparse stencil table (see the module docstring).

    matrix : (n_rows, grid.total) float32 CSR over the concatenated padded source levels.
    levels : the levels (a, b) its columns read, each with the rows to build.  rows : the
    output texel of each matrix row (None: all, in order).  n_dst : output texels.  images : the
    symmetric reduction (None, or see :class:`envshade.envmap.symmetry.Images`).
    """

    key: PlanKey
    matrix: sp.csr_matrix
    levels: dict[tuple[int, int], list[slice]]
    rows: NDArray[np.intp] | None
    n_dst: int
    images: symmetry.Images | None = None
    #: Arrays kept between calls, and the lock of whoever uses them.
    scratch: dict[str, NDArray] = field(default_factory=dict, repr=False)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def nbytes(self) -> int:
        m, rows, images = self.matrix, self.rows, self.images
        extra = (0 if rows is None else rows.nbytes) + (0 if images is None else images.nbytes)
        return int(m.data.nbytes + m.indices.nbytes + m.indptr.nbytes + extra)

    def _scratch(self, name: str, shape: tuple[int, ...], dtype: type, fresh: bool) -> NDArray:
        """A zeroed array kept between calls (its pages are faulted in once: fresh memory is a
        large part of a call's time), or a new one when another thread holds them."""
        if fresh:
            return np.zeros(shape, dtype)
        buf = self.scratch.get(name)
        if buf is None or buf.shape != shape or buf.dtype != dtype:
            buf = self.scratch[name] = np.zeros(shape, dtype)
        return buf

    def _levels(self, data: F32, lanes: int, fresh: bool) -> tuple[F32, Levels]:
        """The source's padded levels, each built into its rows of one (grid.total, lanes)
        store (channels beyond the data's stay zero; rows of levels not built are unset)."""
        layout, shape = get_layout(self.key[0]), self.key[1]
        grid = tp.SourceGrid(layout, shape)
        store = self._scratch(f"store{lanes}", (grid.total, lanes), np.float32, fresh)

        def slot(key: tuple[int, int]) -> F32:
            a, b = key
            P, H, W = shape[0], shape[1] >> b, shape[2] >> a
            off = int(grid.offset[grid.ids[a, b]])
            return store[off : off + P * (H + 2) * (W + 2)].reshape(P, H + 2, W + 2, lanes)

        C = data.shape[-1]
        levels = Levels(layout, shape, data.reshape(shape + (C,)), slot, self.images is None,
                        self.levels)  # fmt: skip
        images = self.images  # (level 0's border: only if an image lies there)
        border = images is None or any(len(f[0]) for k in images.blocks for f in k.border)
        for a, b in self.levels:  # (level 0 read in place: its border only if it is read)
            if (a, b) != (0, 0) or border:
                levels.padded(a, b)
        return store, levels

    def apply(self, data: F32, match_power: bool = False) -> F32:
        """The source texels ``data`` (source array shape, C channels) resampled: (n_dst, C)
        float32 (zeros at output texels outside ``rows``); with ``match_power``, each channel
        scaled so that the solid-angle-weighted mean radiance is the source's
        (:func:`~envshade.envmap.mips.power_scale`)."""
        data = np.asarray(data, np.float32)
        C = data.shape[-1]
        fresh = not self.lock.acquire(blocking=False)
        try:
            store, levels = self._levels(data, C, fresh)
            source_mean = levels.mean()[:C] if match_power else None
            if self.images is not None:
                masked = get_layout(self.key[2]).masked
                out = (np.zeros if masked else np.empty)((self.n_dst + 1, C), np.float32)
                level0 = levels.level(0, 0)[0]
                images, scratch = self.images, self._scratch
                images.apply(self.matrix, level0, store, out, scratch, fresh, source_mean)
                return out[:-1]  # (the spare row: see symmetry.symmetric_stencil)
            values = np.asarray(self.matrix @ store, np.float32)
            out = values if self.rows is None else np.zeros((self.n_dst, C), np.float32)
            if self.rows is not None:
                out[self.rows] = values
            if source_mean is not None:
                dst, shape = get_layout(self.key[2]), self.key[3]
                mean = weighted_mean(out.reshape(shape + (C,)), compact_solid_angles(dst, shape))
                if (factors := power_scale(source_mean, mean)) is not None:
                    scale_rows(out, factors)
            return out
        finally:
            if not fresh:
                self.lock.release()


def build_plan(key: PlanKey) -> Plan:
    """The plan of ``key`` (the method in the module docstring)."""
    reduced = symmetry.symmetric_stencil(key)
    if reduced is not None:
        matrix, levels, images = reduced
        return Plan(key, matrix, levels, None, int(np.prod(key[3])), images)
    src_name, src_shape, dst_name, dst_shape, rotation, filter, antialias = key
    src, dst = get_layout(src_name), get_layout(dst_name)
    taps = tp.Taps(src, src_shape)
    rot = None if rotation is None else np.asarray(rotation, np.float64).reshape(3, 3)
    rows = np.flatnonzero(dst.valid(dst_shape)) if dst.masked else None
    n_rows = int(np.prod(dst_shape)) if rows is None else len(rows)
    ss = tp.supersampling(src, src_shape, dst, dst_shape, n_rows) if antialias else 1
    if ss > 1:
        idx, w = tp.subsampled_taps(taps, dst, dst_shape, rows, ss, rot, filter)
    else:
        texels = np.arange(n_rows) if rows is None else rows
        idx, w = tp.centre_taps(taps, dst, dst_shape, texels, rot, filter, antialias)
    matrix = tp.stencil_matrix(idx, w, taps.grid.total)
    return Plan(key, matrix, rip_runs(taps.reads()), rows, int(np.prod(dst_shape)))


def direction_plan(layout: Layout, shape: Shape, dirs: NDArray, filter: str) -> Plan:
    """A plan that samples a map at arbitrary directions (n, 3): seamless bilinear at level 0
    (``nearest``: the texel holding each direction). Not cached."""
    taps = tp.Taps(layout, shape)
    d = np.asarray(dirs, np.float32).reshape(-1, 3)
    idx = np.empty((len(d), 1 if filter == "nearest" else 4), np.int32)
    w = np.empty(idx.shape, np.float32)
    for part in (slice(c0, c0 + tp.CHUNK) for c0 in range(0, len(d), tp.CHUNK)):
        idx[part], w[part] = taps.read(d[part], filter, None)
    key: PlanKey = (layout.name, shape, "directions", (1, len(d), 1), None, filter, False)
    levels = rip_runs(taps.reads())
    return Plan(key, tp.stencil_matrix(idx, w, taps.grid.total), levels, None, len(d))


class PlanCache:
    """Plans by key, least recently used dropped first: at most ``max_plans`` and
    ``max_bytes`` in all (the last plan is kept whatever its size). Thread-safe."""

    def __init__(self, max_plans: int = 8, max_bytes: int = 1 << 30) -> None:
        self.max_plans, self.max_bytes = max_plans, max_bytes
        self._plans: OrderedDict[PlanKey, Plan] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._plans)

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
def rotation_key(rotation: object) -> tuple[float, ...] | None:
    """A rotation (3x3 orthonormal, or (yaw, pitch, roll) radians) as 9 floats; None for the
    identity or None."""
    r = None if rotation is None else as_array("rotation", rotation)
    r = rotation_matrix(*r) if r is not None and r.shape == (3,) else r
    if r is None:
        return None
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6):
        raise EnvshadeError("rotation must be a 3x3 orthonormal matrix or (yaw, pitch, roll)")
    if np.allclose(r, np.eye(3), atol=1e-15):
        return None
    return tuple(float(v) for v in r.ravel())


def resample(src: Layout, src_shape: Shape, data: F32, dst: Layout, dst_shape: Shape, *,
             rotation: tuple[float, ...] | None = None, filter: str = "bilinear",
             antialias: bool = True, plans: PlanCache | None = None) -> F32:  # fmt: skip
    """``data`` (source array shape, C) resampled to (n_dst, C) through the cached plan; with
    ``antialias``, the power matched (:meth:`Plan.apply`)."""
    key: PlanKey = (src.name, src_shape, dst.name, dst_shape, rotation, filter, antialias)
    return (PLANS if plans is None else plans).get(key).apply(data, match_power=antialias)
