"""Conversion between any two layouts, and rotation: mip-mapped, anti-aliased resampling.

Method (mip-mapped trilinear taps)
    Every output texel t is read at its centre direction d_t (turned by R^T when rotating)
    from the source's mip chain (2 x 2 solid-angle-weighted boxes, power-exact for lat-long
    and cube maps) by seamless bilinear filtering (:mod:`envshade.envmap.sampling`), blended
    between the two levels around lambda = log2(s_t / sigma), the footprint of t over the
    source texel size at d_t (trilinear mip-mapping, Williams 1983). s_t is the output texel's
    edge (sqrt of its solid angle; the row height for lat-long), sigma the source texel's
    (sqrt of the solid angle per texel area). A lat-long source is filtered anisotropically: its
    texels are narrower in u by sin(theta) towards the poles, so its levels form a rip-map
    (u and v halved separately) and the u-level is raised by round(lambda_u - max(lambda, 0)),
    so the polar rows are averaged in u over the output footprint, not aliased.
    Upsampling (lambda <= 0) is plain bilinear. Probes: texels outside the disc are zero and
    carry zero weight (normalised convolution), so the surround is never blended in.

Sub-samples
    Small outputs (under _SAMPLE_BUDGET = 2^19 samples in all) that downsample average ss x ss
    sub-samples per texel (ss = max(4, ceil(1.5 sqrt(texel ratio))), 16 for the disc layouts,
    whose rim texels are stretched without bound), each read trilinearly at its own footprint
    (the longer edge of its sub-texel on the sphere) and weighted by the layout's solid angle
    per texel area; big outputs read one trilinear sample per texel.

Power
    With ``antialias`` each channel is finally scaled so that the output's solid-angle-weighted
    mean radiance equals the source's (total power sum(omega L) then matches to the difference
    of the two layouts' solid-angle sums, under 1e-4); constant maps stay exact (the white
    furnace), as every output texel is a convex combination of source texels. Measured error
    of the gather alone, before this scale: at most 0.15 % for the six shared panoramas through
    lat-long 1024 x 512 <-> cube 296, 2048 x 1024 <-> cube 512 and -> cube 256 (0.0006 % in
    the bench); for tiny maps of a sun or a studio light it is larger (downsampling to 16-48
    texel maps up to 1.6 %; bilinear upsampling of a 16-texel cube face holding a light 5.2 %,
    since a point-sampled tent does not integrate a single bright texel exactly). The scale
    is skipped when it would exceed 10 % (signed or near-zero data).

Symmetric plans (lat-long <-> cube, the common case)
    Without rotation, a conversion between lat-long (width a multiple of 4) and cube maps
    that reads one trilinear sample per output texel commutes with the 16 symmetries of both
    layouts (quarter turns about +Y, the mirrors y -> -y and x -> -x). :mod:`._symmetry` then
    computes the taps of a sixteenth of the output (an eighth of the +-Y faces of a cube and
    of lat-long widths that are not a multiple of 8) and applies them to the source's 16 (8)
    images at once (one CSR product with 16 C columns). The probe layouts (mirror ball, sphere
    map, angular, octahedral) share the two mirrors with lat-long and cube maps, as flips of
    the image: conversions into a probe layout from lat-long or cube maps, and from a probe
    layout (or a cube) into lat-long, take a quadrant's taps (lat-long widths 2 mod 4 also,
    under the mirrors alone); texels outside a probe's disc are set to zero after the
    product. Results equal the general resampler's
    to float32 rounding, except (a) a lat-long source's u-levels stop where the level's width
    is still a multiple of 4 (W / 4 texels for 2048 columns), so the few output texels nearest
    the poles (the centres of the +-Y faces) average over a quarter of the circle of
    longitudes instead of all of it (measured: 8 texels of a 256 x 256 x 6 cube differ, by up
    to 7.5 %), (b) ties of nearest filtering may pick the other texel, and (c) a mirror-ball
    or sphere-map source's whole rim is the one direction -Z, so rounding moves the taps of the
    few output texels around -Z along it (measured: 7 texels of a 200 x 200 x 6 cube, by up
    to 0.3 %). Such a plan is
    built and cached by the first conversion (6 MB for 2048 x 1024 -> cube 512), and keeps
    scratch arrays between calls (S, each of the source's levels) so that repeated calls do
    not pay for fresh memory (page faults are a large part of a first call). The power match
    of even sizes pulls the output's mean back onto S (M^T omega), so the scale rides along
    with the product; odd sizes sum cover . R chunk by chunk and scale after.

Threads
    The big steps of applying a plan (the copies into S, the CSR product and spreading, the
    halvings of every level) run in parts on :func:`._parallel.threads` threads:
    ``ENVSHADE_THREADS`` if set (1 turns them off), else the CPUs this process may use, at
    most 8. NumPy and SciPy release the GIL in these loops. Building a symmetric plan runs on
    one thread: it is many small numpy calls, which ran slower on two threads than on one
    here (GIL hand-overs). Results are the same for any number of threads (each part writes
    its own rows; sums are combined in a fixed order; odd symmetric sizes spread in order).
    No step calls a multithreaded BLAS routine (products are einsum or scipy's sparse
    kernels): OpenBLAS leaves its threads spinning on the cores for a while after such a
    call, which stalls these threads.

Plans (cost)
    The taps and weights depend only on the geometry: (source layout and plane shape, target
    layout and shape, rotation, filter, antialias). The first conversion of a kind computes
    them chunk by chunk (_CHUNK output texels: directions, footprints, four bilinear taps in
    each of two levels), applies each chunk as a small sparse product with the source's
    levels (all built into one zeroed float32 array) and keeps nothing. The second
    conversion of the same kind builds the whole plan: one scipy CSR matrix, a row per output
    texel, at most 8 stored taps a row (two levels x four; zero weights dropped), 8 ss^2 for
    sub-sampled outputs, over the concatenated padded levels. It is kept in an in-memory LRU
    cache (at most _PLAN_CACHE_SIZE = 8 plans and _PLAN_CACHE_BYTES = 1 GiB in all; nothing
    on disk; :func:`clear_plan_cache` empties it); later conversions only build the levels
    and do one CSR product. Memory per plan: 8 bytes (int32 column, float32 weight) per
    stored tap, so up to 64 bytes per output texel: about 72 MB for a cube 512 (1.57 M texels,
    8.2 M taps), 106 MB for a 2048 x 1024 lat-long from a cube 512 (134 MB at most);
    sub-sampled (small) outputs at most 2^19 samples x 8 taps, 32 MB. Results match the
    first call's to float32 rounding (the same taps, summed in another order).
"""

from __future__ import annotations

import functools
import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Sequence

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ..checks import as_array, as_instance, finite_map
from ..errors import EnvshadeError
from . import _parallel, _symmetry
from ._budget import ENV_HINT as _ENV_HINT
from ._budget import check_convert
from .cubelayouts import CUBE_ARRANGEMENTS
from .layouts import ALL_LAYOUTS, POLE_N, POLE_S, Layout, Shape, get_layout
from .maps import MAP_TYPES, EnvMap

__all__ = [
    "convert",
    "rotate",
    "rotation_matrix",
    "default_size",
    "clear_plan_cache",
]

F32 = NDArray[np.float32]
#: Largest allowed correction of the final power scale (beyond it the scale is not applied).
_MAX_POWER_SCALE = 0.1
#: Output texels resampled at a time.
_CHUNK = 1 << 16
#: Output texels of a symmetric plan whose taps are made at a time (fastest here of 2^13,
#: 2^14 and 2^16: 33-35 ms against 37-48 ms with 2^16 for 2048 x 1024 -> cube 512).
_SYM_CHUNK = 1 << 14
#: Most sub-samples per output texel edge, and the budget of samples per conversion.
_MAX_SUPERSAMPLE = 16
_SAMPLE_BUDGET = 1 << 19


def rotation_matrix(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> NDArray[np.float64]:
    """R = R_y(yaw) R_x(pitch) R_z(roll), angles in radians, right-handed.

    Yaw turns about +Y (up), pitch about +X (right), roll about +Z; a direction d moves to R d.
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, spi = math.cos(pitch), math.sin(pitch)
    cr, sr = math.cos(roll), math.sin(roll)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -spi], [0, spi, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def _check_rotation(rotation: ArrayLike | None) -> tuple[float, ...] | None:
    if rotation is None:
        return None
    r = as_array("rotation", rotation)
    if r.shape == (3,):
        r = rotation_matrix(*r)
    if r.shape != (3, 3) or not np.allclose(r @ r.T, np.eye(3), atol=1e-6):
        raise EnvshadeError("rotation must be a 3x3 orthonormal matrix or (yaw, pitch, roll)")
    if np.allclose(r, np.eye(3), atol=1e-15):
        return None
    return tuple(float(v) for v in r.ravel())


def default_size(env: EnvMap, layout: str) -> int:
    """A target ``size`` with about the same angular resolution as ``env``.

    Matches the texel count: 6 N^2 (cube), 2 H^2 (lat-long, paraboloid), N^2 (square layouts);
    the disc layouts get the edge whose disc holds as many texels.
    """
    n = float(np.count_nonzero(env.solid_angles()))
    geo = get_layout(layout)
    if geo.name == "cube":
        s = math.sqrt(n / 6.0)
    elif geo.name in ("latlong", "paraboloid"):
        s = math.sqrt(n / 2.0)
    elif geo.masked:
        s = math.sqrt(4.0 * n / math.pi)
    else:
        s = math.sqrt(n)
    return max(1, int(round(s)))


def _target(layout: str) -> str:
    if layout in CUBE_ARRANGEMENTS or layout == "faces":
        return "cube"
    if layout not in MAP_TYPES:
        raise EnvshadeError(f"unknown layout {layout!r}: use one of {', '.join(ALL_LAYOUTS)}")
    return layout


def convert(
    env: EnvMap,
    layout: str,
    size: int | None = None,
    *,
    rotation: ArrayLike | None = None,
    filter: str = "bilinear",
    antialias: bool = True,
) -> EnvMap:
    """Resample ``env`` into ``layout`` (any name in ALL_LAYOUTS) at ``size``.

    size : face edge for cube layouts, height for lat-long and paraboloid, edge for the square
        layouts; default :func:`default_size`. Cube file arrangements (hcross, vcross, hstrip,
        vstrip, faces) give a :class:`CubeMap`; :func:`envshade.io.save_env` arranges it.
    rotation : 3x3 rotation matrix or (yaw, pitch, roll) radians: radiance from d moves to R d.
    filter : ``bilinear`` (anti-aliased, power-preserving trilinear mip-mapping when
        ``antialias``; plain seamless bilinear otherwise) or ``nearest``.
    Returns a new map; converting to the same layout and size with no rotation returns ``env``.
    From the second conversion of the same kind (source layout and shape, target, rotation,
    filter, antialias) on, a cached resampling plan is reused (see the module docstring and
    :func:`clear_plan_cache`).
    """
    finite_map("env", as_instance("env", env, EnvMap, _ENV_HINT))
    name = _target(layout)
    if filter not in ("bilinear", "nearest"):
        raise EnvshadeError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
    size = check_convert(env, name, default_size(env, name) if size is None else size)
    geo = get_layout(name)
    dst_shape = geo.shape(size)
    rot = _check_rotation(rotation)
    if name == env.layout and dst_shape == env.plane_shape and rot is None:
        return env
    out = _resample(env, geo, dst_shape, rot, filter, bool(antialias) and filter == "bilinear")
    data = out.reshape(geo.array_shape(dst_shape) + (env.channels,))
    return MAP_TYPES[name](data)


def rotate(env: EnvMap, rotation: ArrayLike) -> EnvMap:
    """``env`` turned by a 3x3 rotation or (yaw, pitch, roll) radians, same layout and size."""
    return convert(env, env.layout, env.size, rotation=rotation)


# -- the resampler ---------------------------------------------------------------------------
# -- plans: the resampling as a sparse matrix, cached --------------------------------------------
class _Plan:
    """Every output texel as a weighted sum of texels of the source's padded levels.

    ``matrix`` (n_rows, n_src) float32 CSR: row r is output texel ``rows[r]`` (all texels when
    ``rows`` is None); its columns index the concatenation of the padded levels ``keys`` (each
    (P * (H+2) * (W+2)) rows of :meth:`_Levels.padded`, in that order). At most 8 stored
    entries per row (two levels x four bilinear taps), 8 ss^2 for sub-sampled outputs.
    """

    __slots__ = ("keys", "matrix", "rows", "n_dst", "nbytes")

    def __init__(
        self,
        keys: tuple[tuple[int, int], ...],
        matrix: sp.csr_matrix,
        rows: NDArray[np.intp] | None,
        n_dst: int,
    ) -> None:
        self.keys = keys
        self.matrix = matrix
        self.rows = rows
        self.n_dst = n_dst
        self.nbytes = int(
            matrix.data.nbytes
            + matrix.indices.nbytes
            + matrix.indptr.nbytes
            + (0 if rows is None else rows.nbytes)
        )

    def apply(self, env: EnvMap) -> F32:
        """(n_dst, C) float32: the source's levels through the matrix (zeros outside ``rows``)."""
        src, flat = _level_store(env)
        for a, b in self.keys:
            src.padded(a, b)
        vals = self.matrix @ flat
        return _finish_rows(vals, env.channels, self.rows, self.n_dst)


def _level_store(env: EnvMap) -> tuple[_Levels, F32]:
    """The source's levels, built on demand into one zeroed (rows, width) float32 array (the
    plan's columns): untouched levels and rows cost no memory (lazily zeroed pages)."""
    geo = env.geometry
    latlong = geo.name == "latlong"
    P, H, W = env.plane_shape
    max_v = _halvings(H) if latlong else min(_halvings(H), _halvings(W))
    max_u = _halvings(W) if latlong else max_v
    offsets = _level_offsets(latlong, env.plane_shape, max_u, max_v)
    width = env.channels + (1 if geo.masked else 0)
    flat = np.zeros((_level_rows(env.plane_shape, offsets), width), np.float32)
    return _Levels(env, flat, offsets), flat


def _kept_levels(
    env: EnvMap,
    rows: dict[tuple[int, int], NDArray[np.bool_]] | None,
    buffers: dict[str, np.ndarray],
) -> _Levels:
    """The source's levels for a symmetric plan: each in its own array kept in ``buffers``
    and reused by later calls (they read only the rows and levels they build, so leftovers
    of an earlier call are never read; separate arrays, so that a few rows of a small level
    do not fault in a whole huge page shared with others). ``rows``: for a lat-long source,
    the rows of each level that are read (see :class:`_Levels`). Level 0 stays the map
    itself until :meth:`_Levels.padded` needs it."""
    return _Levels(env, rows=rows, copy0=False, buffers=buffers)


def _finish_rows(vals: F32, C: int, rows: NDArray[np.intp] | None, n_dst: int) -> F32:
    vals = np.asarray(vals, np.float32)
    if vals.shape[1] != C:
        vals = np.ascontiguousarray(vals[:, :C])
    if rows is None:
        return vals
    out = np.zeros((n_dst, C), np.float32)
    out[rows] = vals
    return out


#: Plans kept in memory (least recently used dropped first), at most this many and bytes.
_PLAN_CACHE_SIZE = 8
_PLAN_CACHE_BYTES = 1 << 30
_PlanKey = tuple[str, Shape, str, Shape, tuple[float, ...] | None, str, bool]
_plans: OrderedDict[_PlanKey, _Plan | _symmetry.SymPlan] = OrderedDict()
#: Conversions done once (without a plan): the next one of each builds and keeps its plan.
_seen: OrderedDict[_PlanKey, None] = OrderedDict()
_plans_lock = threading.Lock()


def _get_plan(key: _PlanKey, symmetric: bool = False) -> _Plan | _symmetry.SymPlan:
    """The plan for ``key`` from the LRU cache, built (and cached) on a miss."""
    with _plans_lock:
        plan = _plans.get(key)
        if plan is not None:
            _plans.move_to_end(key)
            return plan
    if symmetric:
        plan = _build_symmetric_plan(*key)
    else:
        built = _build_plan(*key)
        assert isinstance(built, _Plan)
        plan = built
    with _plans_lock:
        _plans[key] = plan
        _plans.move_to_end(key)
        total = sum(p.nbytes for p in _plans.values())
        while len(_plans) > 1 and (len(_plans) > _PLAN_CACHE_SIZE or total > _PLAN_CACHE_BYTES):
            _, old = _plans.popitem(last=False)
            total -= old.nbytes
    return plan


def clear_plan_cache() -> None:
    """Forget every cached resampling plan (see :func:`convert`)."""
    with _plans_lock:
        _plans.clear()
        _seen.clear()


def _resample(
    env: EnvMap,
    dg: Layout,
    dst_shape: Shape,
    rot: tuple[float, ...] | None,
    filter: str,
    antialias: bool,
) -> F32:
    key: _PlanKey = (env.layout, env.plane_shape, dg.name, dst_shape, rot, filter, antialias)
    if _symmetric(env.geometry, env.plane_shape, dg, dst_shape, rot, antialias):
        sym = _get_plan(key, symmetric=True)
        assert isinstance(sym, _symmetry.SymPlan)
        return _apply_symmetric(sym, env, antialias)
    with _plans_lock:
        plan = _plans.get(key)
        if plan is not None:
            _plans.move_to_end(key)
        first = plan is None and key not in _seen
        if first:
            _seen[key] = None
            while len(_seen) > 4 * _PLAN_CACHE_SIZE:
                _seen.popitem(last=False)
    if first:
        # The first conversion of its kind applies its taps chunk by chunk and keeps nothing
        # (storing the plan costs more than the conversion); the second one builds the plan.
        res = _build_plan(*key, env=env)
        assert not isinstance(res, _Plan)
        out = res
    else:
        got = plan or _get_plan(key)
        assert isinstance(got, _Plan)
        out = got.apply(env)
    if antialias:
        _match_power(out, dg, dst_shape, env)
    return out


@functools.lru_cache(maxsize=64)
def _symmetric(
    sg: Layout, src_shape: Shape, dg: Layout, dst_shape: Shape, rot: object, antialias: bool
) -> bool:
    """Whether the conversion can use a symmetric plan (:mod:`._symmetry`): between lat-long
    (widths a multiple of 4), cube and, under the two mirrors, the square probe layouts; no
    rotation, one sample per output texel. (Cached: asked on every conversion.)"""
    if rot is not None:
        return False
    if _symmetry.plan_blocks(sg, src_shape, dg, dst_shape) is None:
        return False
    rows = np.flatnonzero(dg.valid(dst_shape)) if dg.masked else None  # (as _build_plan)
    return not antialias or _supersample(sg, src_shape, dg, dst_shape, rows) == 1


def _build_symmetric_plan(
    src_layout: str,
    src_shape: Shape,
    dst_name: str,
    dst_shape: Shape,
    rot_t: tuple[float, ...] | None,
    filter: str,
    antialias: bool,
) -> _symmetry.SymPlan:
    """The taps of the representative output texels (see :mod:`._symmetry`), as a plan.

    A lat-long source's u-levels stop where the level's width is still a multiple of 4 (so
    that a quarter turn is a shift of its columns): texels within a few source texels of the
    poles of the output are then averaged over at least a quarter of the circle, not all of it.
    """
    assert rot_t is None
    sg, dg = get_layout(src_layout), get_layout(dst_name)
    pl = _Taps(sg, src_shape)
    bl = _symmetry.plan_blocks(sg, src_shape, dg, dst_shape)
    assert bl is not None
    if pl.latlong and any(_symmetry.GROUP[gi][0] for blk in bl for gi in blk[5]):
        pl.max_u = min(pl.max_u, _halvings(src_shape[2]) - 2)  # (quarter turns: see above)
    rows = _symmetry.block_rows(dst_shape, bl)
    omega = _compact_weights(dg, dst_shape)
    if antialias:
        _dst_size(dg, dst_shape, rows[:1])
    k = _tap_count(filter, antialias)
    q = max(k // 4, 1)
    n = len(rows)
    idx = np.empty((n, k), np.int32)
    w = np.empty((n, k), np.float32)
    place = (np.empty((n, q), np.int16), np.empty((n, q), np.int32), np.empty((n, q), np.int32))

    n_ids = len(pl.offsets) * src_shape[0]  # box ids: level id * planes + plane
    edges = np.cumsum([0] + [(j1 - j0) * (i1 - i0) for _, j0, j1, i0, i1, _ in bl]).tolist()

    # Directions, footprints and taps of F, a chunk at a time (small temporaries stay in the
    # caches and need no fresh pages), and the bounds of what each block's taps read (see
    # SymPlan), while in the cache. On one thread: these steps are many small numpy calls,
    # which ran slower on two threads than on one here (GIL hand-overs; 2048 x 1024 -> cube
    # 512: 50-53 ms against 34-46 ms).
    bounds: list[_symmetry.Bounds | None] = [None] * len(bl)
    for b in range(len(bl)):
        for c0 in range(edges[b], edges[b + 1], _SYM_CHUNK):
            sl = slice(c0, min(c0 + _SYM_CHUNK, edges[b + 1]))
            r = rows[sl]
            s_t = _dst_size(dg, dst_shape, r) if antialias else None
            d = _dst_dirs(dg, dst_shape, r)
            here = _symmetry.place_rows(place, sl)
            if filter == "nearest":
                _read(pl, d, None, filter, antialias, s_t, (idx[sl], w[sl]))
                _place_nearest(pl, idx[sl, 0], _symmetry.place_rows(here, slice(None), 0))
            else:
                _read(pl, d, None, filter, antialias, s_t, (idx[sl], w[sl]), here)
            bounds[b] = _symmetry.merge_bounds(bounds[b], _symmetry.tap_bounds(n_ids, w[sl], here))
    shapes = {key: pl.level_shape(*key) for key in pl.offsets}
    return _symmetry.SymPlan(sg, dg, dst_shape, shapes, idx, w, place, bl, omega, bounds)


def _place_nearest(pl: _Taps, taps: NDArray[np.int32], place: _Placed) -> None:
    """``place`` (see :data:`_Placed`) of taps into the padded level 0."""
    P, H, W = pl.shape0
    rel = taps - pl.offsets[(0, 0)]
    p, rem = np.divmod(rel, (H + 2) * (W + 2))
    r, c = np.divmod(rem, W + 2)
    place[0][...] = pl.key_id[(0, 0)] * P + p
    place[1][...] = r
    place[2][...] = c


def _apply_symmetric(plan: _symmetry.SymPlan, env: EnvMap, antialias: bool) -> F32:
    """Resample ``env`` through a symmetric plan (and match its power, with ``antialias``)."""
    with plan.borrow() as buffers:
        src = _kept_levels(env, plan.level_rows, buffers)
        levels = {}
        for key in plan.keys:
            if key in plan.bare:
                levels[key] = (src.level(*key)[0], False)
                continue
            pad, (P, H, W) = src.padded(*key)
            levels[key] = (pad.reshape(P, H + 2, W + 2, -1), True)
        mean = _mean_radiance(env.geometry, env.plane_shape, env.flat()) if antialias else None
        return plan.apply(levels, env.channels, mean, _MAX_POWER_SCALE, buffers)


def _build_plan(
    src_layout: str,
    src_shape: Shape,
    dst_name: str,
    dst_shape: Shape,
    rot_t: tuple[float, ...] | None,
    filter: str,
    antialias: bool,
    env: EnvMap | None = None,
) -> _Plan | F32:
    """Taps and weights of every output texel (the method in the module docstring), as a
    plan; given ``env``, that map resampled instead (one-texel-per-sample outputs are then
    resampled chunk by chunk, each chunk's taps applied and dropped)."""
    dg = get_layout(dst_name)
    pl = _Taps(get_layout(src_layout), src_shape)
    rot = None if rot_t is None else np.asarray(rot_t, dtype=np.float64).reshape(3, 3)
    n_dst = int(np.prod(dst_shape))
    rows: NDArray[np.intp] | None = None
    if dg.masked:
        rows = np.flatnonzero(dg.valid(dst_shape))
    ss = _supersample(pl.geo, src_shape, dg, dst_shape, rows) if antialias else 1
    if ss == 1:
        dirs = _dst_dirs(dg, dst_shape, rows)
        s_t = _dst_size(dg, dst_shape, rows) if antialias else None
        if env is not None:
            src, flat = _level_store(env)
            vals = np.empty((len(dirs), env.channels), np.float32)
            for c0 in range(0, len(dirs), _CHUNK):
                sl = slice(c0, c0 + _CHUNK)
                i_c, w_c = _read(
                    pl, dirs[sl], rot, filter, antialias, None if s_t is None else s_t[sl]
                )
                for key in pl.used:
                    src.padded(*key)
                n_c, k = i_c.shape
                if k == 8 and not w_c[:, 4:].any():
                    # No texel of the chunk blends in a second level (upsampling).
                    k, i_c, w_c = (
                        4,
                        np.ascontiguousarray(i_c[:, :4]),
                        np.ascontiguousarray(w_c[:, :4]),
                    )
                m = sp.csr_matrix(
                    (w_c.reshape(-1), i_c.reshape(-1), np.arange(n_c + 1, dtype=np.int32) * k),
                    shape=(n_c, pl.total),
                )
                vals[sl] = (m @ flat)[:, : env.channels]
            return _finish_rows(vals, env.channels, rows, n_dst)
        idx, w = _read(pl, dirs, rot, filter, antialias, s_t)
    else:
        # Small outputs, and layouts whose texels can be far from square on the sphere (the rim
        # of a probe, the folds of the octahedron), average ss x ss sub-samples over each
        # texel's footprint, weighted by the layout's solid angle per texel area there.
        pc3, xc3, yc3 = dg.centres(dst_shape)
        pc, xc, yc = pc3.reshape(-1), xc3.reshape(-1), yc3.reshape(-1)
        if rows is not None:
            pc, xc, yc = pc[rows], xc[rows], yc[rows]
        idx_parts, w_parts = [], []
        wsum = np.zeros(len(xc), np.float64)
        off = (np.arange(ss) + 0.5) / ss - 0.5
        for oy in off:
            for ox in off:
                xq, yq = xc + ox, yc + oy
                d, ok = dg.texel_to_dir(pc, xq, yq, dst_shape)
                jac = dg.jacobian(pc, xq, yq, dst_shape) * ok
                # The sub-sample's footprint: the longer of its two edges on the sphere (the
                # rim of a probe stretches texels tangentially by a large factor).
                h = 1.0 / ss
                ex = np.linalg.norm(dg.texel_to_dir(pc, xq + h, yq, dst_shape)[0] - d, axis=-1)
                ey = np.linalg.norm(dg.texel_to_dir(pc, xq, yq + h, dst_shape)[0] - d, axis=-1)
                s_q = np.maximum(ex, ey).astype(np.float32)
                i_q, w_q = _read(pl, d.astype(np.float32), rot, filter, True, s_q)
                idx_parts.append(i_q)
                w_parts.append(w_q.astype(np.float64) * jac[:, None])
                wsum += jac
        idx = np.concatenate(idx_parts, axis=1)
        w64 = np.concatenate(w_parts, axis=1)
        centre = wsum <= 0
        w64 /= np.where(centre, 1.0, wsum)[:, None]
        w = w64.astype(np.float32)
        if centre.any():
            dc = _dst_dirs(dg, dst_shape, rows)[centre]
            sub = np.flatnonzero(centre) if rows is None else rows[centre]
            s_c = _dst_size(dg, dst_shape, sub)
            i_c, w_c = _read(pl, dc, rot, filter, True, s_c)
            k = i_c.shape[1]
            ci = np.flatnonzero(centre)
            idx[ci, :k] = i_c
            w[ci] = 0.0
            w[ci, :k] = w_c
    n_rows, k = idx.shape
    if max(pl.total, n_rows * k) >= 2**31:
        raise ValueError("conversion too large for one resampling plan (2^31 taps)")
    matrix = sp.csr_matrix(
        (w.reshape(-1), idx.reshape(-1), np.arange(n_rows + 1, dtype=np.int32) * k),
        shape=(n_rows, pl.total),
    )
    matrix.eliminate_zeros()
    plan = _Plan(tuple(pl.used), matrix, rows, n_dst)
    return plan if env is None else plan.apply(env)


def _supersample(
    sg: Layout, src_shape: Shape, dg: Layout, dst_shape: Shape, rows: NDArray[np.intp] | None
) -> int:
    """Sub-samples per output texel edge, within a budget of _SAMPLE_BUDGET samples in all
    (so big outputs, where one trilinear read per texel is accurate, read 1).

    When downsampling: enough to step finer than the source texels (ceil(1.5 sqrt(texel
    ratio))) and at least 4, so that the power of small bright sources lands where it belongs
    in small outputs; the disc layouts (whose rim texels are stretched without bound) 16.
    Upsampling and equal sizes read 1 (plain bilinear at the texel centres).
    """
    n_dst = float(np.prod(dst_shape) if rows is None else len(rows))
    n_src = float(np.prod(src_shape))
    if sg.masked:
        n_src = float(np.count_nonzero(sg.valid(src_shape)))
    want = 1
    if n_src > n_dst:
        want = max(4, math.ceil(1.5 * math.sqrt(n_src / max(n_dst, 1.0))))
    if dg.masked:
        want = 16
    cap = int(math.sqrt(_SAMPLE_BUDGET / max(n_dst, 1.0)))
    return max(1, min(want, cap, _MAX_SUPERSAMPLE))


_Tapped = tuple[NDArray[np.int32], F32]


def _read(
    pl: _Taps,
    dirs: F32,
    rot: NDArray[np.float64] | None,
    filter: str,
    antialias: bool,
    s_full: F32 | None,
    out: _Tapped | None = None,
    place: _Placed | None = None,
) -> _Tapped:
    """Taps (n, k) (columns of the plan's matrix) and weights (n, k) float32 of the source at
    output directions ``dirs`` (n, 3); k = 1 (nearest), 4 (bilinear) or 8 (trilinear).
    ``s_full`` (n,) the footprint edge (radians) of each, None for plain bilinear. Written
    into ``out`` if given; ``place``, if given, gets where the first tap of each group of
    four lies (see :meth:`_Taps.bilinear_at`; not for nearest filtering).

    Works in chunks of _CHUNK texels, so that the temporaries stay in the CPU caches.
    """
    n = len(dirs)
    k = _tap_count(filter, s_full is not None)
    if out is None:
        out = (np.empty((n, k), np.int32), np.empty((n, k), np.float32))
    idx, w = out
    r32 = None if rot is None else rot.astype(np.float32)
    for c0 in range(0, n, _CHUNK):
        sl = slice(c0, c0 + _CHUNK)
        d = dirs[sl]
        if r32 is not None:
            # row vectors: (R^T d)^T = d^T R (einsum, not BLAS: see _mean_radiance)
            d = np.einsum("nk,kj->nj", d, r32)
        p, x, y, sig_v, sig_u = _src_coords(pl.geo, pl.shape0, d, need_size=antialias)
        if filter == "nearest":
            idx[sl, 0] = pl.nearest(p, x, y)
            w[sl] = 1.0
        elif s_full is None or sig_v is None:
            lev0 = np.full(len(p), pl.key_id[(0, 0)], np.int16)
            one = np.ones(len(p), np.float32)
            here = None if place is None else _symmetry.place_rows(place, sl, 0)
            pl.bilinear_at(lev0, p, x, y, one, (idx[sl], w[sl]), None, here)
            pl.finish(idx[sl], w[sl], p, x, y)
        else:
            _trilinear(pl, p, x, y, s_full[sl], sig_v, sig_u, idx[sl], w[sl], place, sl)
    return idx, w


_Placed = _symmetry.Place  # where taps lie (see there)


def _tap_count(filter: str, antialias: bool) -> int:
    """Taps per output sample: 1 (nearest), 4 (bilinear) or 8 (trilinear)."""
    return 1 if filter == "nearest" else (8 if antialias else 4)


def _trilinear(
    pl: _Taps,
    p: NDArray[np.intp],
    x: F32,
    y: F32,
    s_t: F32,
    sig_v: F32,
    sig_u: F32 | None,
    idx: NDArray[np.int32],
    w: F32,
    place: _Placed | None = None,
    rows: slice = slice(None),
) -> None:
    """Blend of two mip (rip) levels per output texel, lambda = log2(footprint / texel):
    taps and weights into ``idx`` and ``w`` (n, 8), the lower level's in the first four
    (where they lie into rows ``rows`` of ``place``, if given)."""
    lam = np.log2(np.maximum(s_t / np.maximum(sig_v, 1e-30), 1e-30))
    lam0 = np.maximum(lam, 0.0)
    lo = np.floor(lam0)
    t = (lam0 - lo).astype(np.float32)
    lo_i = lo.astype(np.int32)
    top = pl.max_v
    capped = lo_i >= top
    lo_i = np.minimum(lo_i, top)
    t[capped] = 0.0
    if sig_u is None:
        a_lo = lo_i
        delta = None
    else:
        lam_u = np.log2(np.maximum(s_t / np.maximum(sig_u, 1e-30), 1e-30))
        delta = np.maximum(np.rint(lam_u - lam0), 0).astype(np.int32)
        a_lo = np.minimum(lo_i + delta, pl.max_u)
    w_lo = np.float32(1.0) - t
    # The next level up (zero weights are dropped from plans).
    b_hi = np.minimum(lo_i + 1, top)
    a_hi = b_hi if delta is None else np.minimum(b_hi + delta, pl.max_u)
    pl0 = None if place is None else _symmetry.place_rows(place, rows, 0)
    pl1 = None if place is None else _symmetry.place_rows(place, rows, 1)
    pl.bilinear_at(pl.id_table[a_lo, lo_i], p, x, y, w_lo, (idx[:, :4], w[:, :4]), None, pl0)
    hi = t > 0
    n_hi = int(np.count_nonzero(hi))
    if n_hi > len(t) // 2:
        # Most texels blend in the next level: its taps for all (weight 0 where t = 0).
        lev1 = pl.id_table[a_hi, b_hi]
        pl.bilinear_at(lev1, p, x, y, t, (idx[:, 4:], w[:, 4:]), hi, pl1)
    else:
        # Few (or none) do: the others repeat their first taps with weight 0.
        idx[:, 4:] = idx[:, :4]
        w[:, 4:] = 0.0
        if pl0 is not None and pl1 is not None:
            pl1[0][...], pl1[1][...], pl1[2][...] = pl0
        if n_hi:
            sel = np.flatnonzero(hi)
            lev1 = pl.id_table[a_hi[sel], b_hi[sel]]
            taps = (np.empty((n_hi, 4), np.int32), np.empty((n_hi, 4), np.float32))
            at: _Placed | None = None
            if pl1 is not None:
                at = (np.empty(n_hi, np.int16), np.empty(n_hi, np.int32), np.empty(n_hi, np.int32))
            pl.bilinear_at(lev1, p[sel], x[sel], y[sel], t[sel], taps, None, at)
            idx[sel, 4:], w[sel, 4:] = taps
            if pl1 is not None and at is not None:
                pl1[0][sel], pl1[1][sel], pl1[2][sel] = at
    pl.finish(idx, w, p, x, y)


def _match_power(out: F32, dg: Layout, dst_shape: Shape, env: EnvMap) -> None:
    """Scale each channel so the output's mean radiance (solid-angle weighted) is the source's."""
    mean_src = _mean_radiance(env.geometry, env.plane_shape, env.flat())
    mean_dst = _mean_radiance(dg, dst_shape, out)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = mean_src / mean_dst
    ok = np.isfinite(scale) & (np.abs(scale - 1.0) < _MAX_POWER_SCALE)
    if ok.any():
        out *= np.where(ok, scale, 1.0).astype(np.float32)


def _mean_radiance(geo: Layout, shape: Shape, flat: F32) -> NDArray[np.float64]:
    """sum(omega L) / sum(omega) per channel, float64 (cube faces and lat-long rows share
    their solid angles, so those sum first)."""
    P, H, W = shape
    C = flat.shape[-1]
    w = _compact_weights(geo, shape)
    if geo.name in ("latlong", "cube"):
        # Blocks of rows (on worker threads), each summed in float32, then added in order in
        # float64 (the same for any number of threads). einsum, not BLAS: a multithreaded
        # BLAS call leaves its threads spinning on the cores for a while after it returns,
        # which stalls the resampler's own threads.
        blocks = [slice(j, min(j + _MEAN_ROWS, H)) for j in range(0, H, _MEAN_ROWS)]
        if geo.name == "latlong":
            row = w[0, :, 0].astype(np.float32)
            rows = flat.reshape(H, W * C)

            def part(sl: slice) -> NDArray[np.float64]:
                v = np.einsum("h,hk->k", row[sl], rows[sl]).reshape(W, C)
                return np.asarray(v.sum(axis=0, dtype=np.float64))

            total_w = float(w.sum()) * W
        else:
            wf = w[0].astype(np.float32)
            faces = flat.reshape(6, H, W * C)

            def part(sl: slice) -> NDArray[np.float64]:
                summed = faces[:, sl].sum(axis=0).reshape(-1, C)
                v = np.einsum("n,nc->c", wf[sl].reshape(-1), summed)
                return np.asarray(v, np.float64)

            total_w = 6.0 * float(w.sum())
        total = np.zeros(C, np.float64)
        for v in _parallel.run([functools.partial(part, b) for b in blocks]):
            total += v
        return np.asarray(total / total_w)
    wf = w.reshape(-1)
    return np.asarray(np.einsum("n,nc->c", wf, flat.astype(np.float64)) / wf.sum())


def _compact_weights(geo: Layout, shape: Shape) -> NDArray[np.float64]:
    """Texel solid angles in a broadcastable shape: (1, H, 1) for lat-long (rows share them),
    (1, N, N) for the cube (faces share them), (P, H, W) for the rest; read-only, cached."""
    return _compact_weights_of(geo.name, tuple(shape))


@functools.lru_cache(maxsize=16)
def _compact_weights_of(name: str, shape: Shape) -> NDArray[np.float64]:
    w = _compact_weights_new(get_layout(name), shape)
    w.setflags(write=False)
    return w


def _compact_weights_new(geo: Layout, shape: Shape) -> NDArray[np.float64]:
    P, H, W = shape
    if geo.name == "latlong":
        ct = np.cos(np.pi * np.arange(H + 1) / H)
        return ((2.0 * np.pi / W) * (ct[:-1] - ct[1:]))[None, :, None]
    if geo.name == "cube":
        # The closed form of cube_solid_angles, for one face, on the texels from the middle
        # on (the corner function atan2(xy, sqrt(x^2 + y^2 + 1)) is odd in x and y, so the
        # texels' solid angles are mirror-symmetric), then mirrored (no big temporaries).
        m = H // 2
        e = np.linspace(-1.0, 1.0, H + 1)[m:]
        area = np.arctan2(e[:, None] * e[None, :], np.sqrt(e[:, None] ** 2 + e[None, :] ** 2 + 1))
        q = area[1:, 1:] - area[:-1, 1:] - area[1:, :-1] + area[:-1, :-1]
        # texel m + a is q[a]; texel m - 1 - a is q[a] (even H) or q[a + 1] (odd H)
        odd = H % 2
        full = np.empty((H, H))
        full[m:, m:] = q
        full[:m, m:] = q[odd:][::-1]
        full[:, :m] = full[:, m + odd :][:, ::-1]
        return full[None]
    return np.array(geo.solid_angles(shape))


@functools.lru_cache(maxsize=8)
def _cube_edges(shape: Shape) -> F32:
    """(N * N,) float32: sqrt of the solid angle of each texel of a cube face (read-only)."""
    e = np.sqrt(_compact_weights(get_layout("cube"), shape)[0]).astype(np.float32).reshape(-1)
    e.setflags(write=False)
    return e


# -- geometry in float32 -------------------------------------------------------------------------
def _dst_dirs(geo: Layout, shape: Shape, rows: NDArray[np.intp] | None) -> F32:
    """Unit directions of the output texel centres, (n, 3) float32 (only ``rows`` if given)."""
    P, H, W = shape
    if rows is not None and geo.name in ("cube", "latlong"):
        return _dst_dirs_at(geo, shape, rows)
    if geo.name == "cube":
        c = (np.arange(H, dtype=np.float32) + 0.5) * np.float32(2.0 / H) - 1.0
        sc = c[None, :]
        tc = c[:, None]
        inv = 1.0 / np.sqrt(1.0 + sc * sc + tc * tc)
        a, b = sc * inv, tc * inv
        # Only the faces that hold a row asked for.
        faces = range(6) if rows is None else np.unique(rows // (H * H)).tolist()
        d = np.zeros((6, H, H, 3), np.float32)
        # Faces +X, -X, +Y, -Y, +Z, -Z: (sc, tc) -> direction, the OpenGL table inverted.
        for f in faces:
            for k, e in enumerate(_CUBE_FACE_EXPR[f]):
                d[f, :, :, k] = _face_term(e, a, b, inv)
        out = d.reshape(-1, 3)
    elif geo.name == "latlong":
        phi = (np.arange(W, dtype=np.float64) + 0.5) * (2.0 * np.pi / W)
        th = (np.arange(H, dtype=np.float64) + 0.5) * (np.pi / H)
        st, ct = np.sin(th).astype(np.float32), np.cos(th).astype(np.float32)
        sp, cp = np.sin(phi).astype(np.float32), np.cos(phi).astype(np.float32)
        d = np.empty((H, W, 3), np.float32)
        d[..., 0] = -sp[None, :] * st[:, None]
        d[..., 1] = ct[:, None]
        d[..., 2] = cp[None, :] * st[:, None]
        out = d.reshape(-1, 3)
    else:
        out = np.asarray(geo.texel_directions(shape).reshape(-1, 3), np.float32)
    return out if rows is None else out[rows]


def _dst_dirs_at(geo: Layout, shape: Shape, rows: NDArray[np.intp]) -> F32:
    """:func:`_dst_dirs` of cube and lat-long maps at the texels ``rows`` (n,) only, by the
    same float32 operations (so the same values)."""
    P, H, W = shape
    out = np.empty((len(rows), 3), np.float32)
    if geo.name == "cube":
        c = (np.arange(H, dtype=np.float32) + 0.5) * np.float32(2.0 / H) - 1.0
        face, rem = np.divmod(rows, H * H)
        j, i = np.divmod(rem, H)
        sc, tc = c[i], c[j]
        inv = 1.0 / np.sqrt(1.0 + sc * sc + tc * tc)
        a, b = sc * inv, tc * inv
        # Runs of rows on one face (slices, not fancy indexing: blocks are row-major).
        cut = np.flatnonzero(face[1:] != face[:-1]) + 1
        for r0, r1 in zip(np.r_[0, cut].tolist(), np.r_[cut, len(face)].tolist(), strict=True):
            sl = slice(r0, r1)
            for k, e in enumerate(_CUBE_FACE_EXPR[int(face[r0])]):
                out[sl, k] = _face_term(e, a[sl], b[sl], inv[sl])
        return out
    phi = (np.arange(W, dtype=np.float64) + 0.5) * (2.0 * np.pi / W)
    th = (np.arange(H, dtype=np.float64) + 0.5) * (np.pi / H)
    st, ct = np.sin(th).astype(np.float32), np.cos(th).astype(np.float32)
    sp, cp = np.sin(phi).astype(np.float32), np.cos(phi).astype(np.float32)
    j, i = np.divmod(rows, W)
    s_j = st[j]
    out[:, 0] = -sp[i] * s_j
    out[:, 1] = ct[j]
    out[:, 2] = cp[i] * s_j
    return out


# For each face, each direction component as (term, sign): term 0 = sc, 1 = tc, 2 = 1.
_CUBE_FACE_EXPR = (
    ((2, 1), (1, -1), (0, -1)),  # +X: ( 1, -tc, -sc)
    ((2, -1), (1, -1), (0, 1)),  # -X: (-1, -tc,  sc)
    ((0, 1), (2, 1), (1, 1)),  # +Y: (sc,  1,  tc)
    ((0, 1), (2, -1), (1, -1)),  # -Y: (sc, -1, -tc)
    ((0, 1), (1, -1), (2, 1)),  # +Z: (sc, -tc,  1)
    ((0, -1), (1, -1), (2, -1)),  # -Z: (-sc, -tc, -1)
)


def _face_term(
    e: tuple[int, int], a: NDArray[np.floating], b: NDArray[np.floating], inv: NDArray[np.floating]
) -> NDArray[np.floating]:
    term, sign = e
    v = a if term == 0 else (b if term == 1 else inv)
    return v if sign > 0 else -v


def _src_coords(
    geo: Layout, shape: Shape, d: F32, need_size: bool
) -> tuple[NDArray[np.intp], F32, F32, F32 | None, F32 | None]:
    """Source plane and texel coordinates of unit directions d (n, 3), level 0.

    Also (when ``need_size``) the source texel edge sigma (radians) there: along v and u for
    lat-long (sigma_u = sigma_v sin(theta) W' / W'), isotropic for the others (sigma_u None).
    """
    P, H, W = shape
    x_, y_, z_ = d[:, 0], d[:, 1], d[:, 2]
    if geo.name == "latlong":
        rho = np.sqrt(x_ * x_ + z_ * z_)
        u = np.arctan2(-x_, z_) * np.float32(1.0 / (2.0 * np.pi))
        u = np.where(u < 0, u + np.float32(1.0), u)
        v = np.float32(0.5) - np.arctan2(y_, rho) * np.float32(1.0 / np.pi)
        px = np.zeros(len(d), np.intp)
        xs = (u * np.float32(W)).astype(np.float32)
        ys = (v * np.float32(H)).astype(np.float32)
        if not need_size:
            return px, xs, ys, None, None
        sig_v = np.full(len(d), np.pi / H, np.float32)
        sig_u = (rho / np.sqrt(rho * rho + y_ * y_)) * np.float32(2.0 * np.pi / W)
        return px, xs, ys, sig_v, sig_u.astype(np.float32)
    if geo.name == "cube":
        ax, ay, az = np.abs(x_), np.abs(y_), np.abs(z_)
        isx = (ax >= ay) & (ax >= az)
        isy = ~isx & (ay >= az)
        ma = np.where(isx, x_, np.where(isy, y_, z_))
        neg = ma < 0
        sgn = np.where(neg, np.float32(-1.0), np.float32(1.0))
        sc = np.where(isx, -sgn * z_, np.where(isy, x_, sgn * x_))
        tc = np.where(isy, sgn * z_, -y_)
        am = np.abs(ma)
        inv = np.float32(1.0) / np.where(am > 0, am, np.float32(1.0))
        sc *= inv
        tc *= inv
        axis = np.where(isx, 0, np.where(isy, 1, 2))
        face = (2 * axis + neg).astype(np.intp)
        n = np.float32(H)
        xs = (sc + np.float32(1.0)) * (np.float32(0.5) * n)
        ys = (tc + np.float32(1.0)) * (np.float32(0.5) * n)
        if not need_size:
            return face, xs, ys, None, None
        sig = np.float32(2.0 / H) * (np.float32(1.0) + sc * sc + tc * tc) ** np.float32(-0.75)
        return face, xs, ys, sig.astype(np.float32), None
    d64 = d.astype(np.float64)
    pp, x64, y64 = geo.dir_to_texel(d64, shape)
    pp = np.asarray(pp, np.intp)
    xs, ys = x64.astype(np.float32), y64.astype(np.float32)
    if not need_size:
        return pp, xs, ys, None, None
    sig = np.sqrt(np.maximum(geo.jacobian(pp, x64, y64, shape), 0.0)).astype(np.float32)
    return pp, xs, ys, sig, None


def _dst_size(geo: Layout, shape: Shape, rows: NDArray[np.intp] | None) -> F32:
    """Edge (radians) of each output texel: sqrt(solid angle); lat-long: its longer side."""
    P, H, W = shape
    if geo.name == "latlong":
        th = (np.arange(H) + 0.5) * (np.pi / H)
        side = np.maximum(np.pi / H, (2.0 * np.pi / W) * np.sin(th)).astype(np.float32)
        if rows is not None:
            return side[rows // W]
        s = np.repeat(side, W)
    elif geo.name == "cube":
        face = _cube_edges(shape)
        if rows is not None:
            return face[rows % (H * W)]
        s = np.tile(face, 6)
    else:
        s = np.sqrt(geo.solid_angles(shape)).astype(np.float32).reshape(-1)
    return s if rows is None else s[rows]


def _level_offsets(
    latlong: bool, shape: Shape, max_u: int, max_v: int
) -> dict[tuple[int, int], int]:
    """First row of every possible level (a, b) of a source of ``shape`` in the concatenation
    of its padded levels (lat-long: the whole rip-map; otherwise the mip chain)."""
    P, H, W = shape
    keys = (
        [(a, b) for b in range(max_v + 1) for a in range(max_u + 1)]
        if latlong
        else [(a, a) for a in range(max_v + 1)]
    )
    offsets, row = {}, 0
    for a, b in keys:
        offsets[(a, b)] = row
        row += P * ((H >> b) + 2) * ((W >> a) + 2)
    return offsets


def _level_rows(shape: Shape, offsets: dict[tuple[int, int], int]) -> int:
    P, H, W = shape
    a, b = next(reversed(offsets))
    return offsets[(a, b)] + P * ((H >> b) + 2) * ((W >> a) + 2)


# -- the source's levels -------------------------------------------------------------------------
class _Levels:
    """The source's mip (lat-long: rip) levels, padded for seamless bilinear filtering.

    Level (a, b) has its columns halved a times and its rows b times (a == b except for
    lat-long), by solid-angle-weighted 2-box means, built on demand. Each level is stored as
    a (P * (H + 2) * (W + 2), C') float32 array with the layout's seamless borders filled in
    (cube corners: the mean of the three texels that meet there; lat-long: the pole values);
    masked layouts carry an extra channel, the validity, and zero radiance where invalid.
    """

    def __init__(
        self,
        env: EnvMap,
        store: F32 | None = None,
        offsets: dict[tuple[int, int], int] | None = None,
        rows: dict[tuple[int, int], NDArray[np.bool_]] | None = None,
        copy0: bool = True,
        buffers: dict[str, np.ndarray] | None = None,
    ) -> None:
        self.geo = env.geometry
        #: Where levels outside ``store`` are kept between calls (see :func:`_level_store`).
        self._keep = buffers
        self.shape0 = env.plane_shape
        self.channels = env.channels
        self.masked = self.geo.masked
        self.latlong = self.geo.name == "latlong"
        #: Channels stored per texel: the radiance, and the validity for masked layouts.
        self.width = self.channels + (1 if self.masked else 0)
        self._stride = self.width
        #: Levels named in ``offsets`` live in ``store`` (zeros, (rows, width)) from row
        #: offsets[key] on; the rest (and all when no store is given) apart.
        self._store = store
        self._offsets = offsets or {}
        P, H, W = self.shape0
        C = self.channels
        self._buf: dict[tuple[int, int], F32] = {}
        self._lv: dict[tuple[int, int], tuple[F32, NDArray[np.float64]]] = {}
        self._pad: dict[tuple[int, int], tuple[F32, Shape]] = {}
        #: Lat-long only: the rows of each level to compute (the others stay zero), with
        #: the rows their children are made from; None: all.
        self._rows = None if rows is None or not self.latlong else _parent_rows(rows)
        w = _compact_weights(self.geo, self.shape0)
        data = env.data.reshape(self.shape0 + (C,))
        self.max_v = _halvings(H) if self.latlong else min(_halvings(H), _halvings(W))
        self.max_u = _halvings(W) if self.latlong else self.max_v
        if not copy0 and not self.masked:
            # Level 0 is the map itself; it is copied (padded) only if :meth:`padded` asks.
            self._lv[(0, 0)] = (np.asarray(data, np.float32), w)
            return
        inner = self._new((0, 0), self.shape0, w)[..., :C]
        if self.masked:
            np.copyto(inner, data, where=self.geo.valid(self.shape0)[..., None])
        else:
            inner[...] = data

    def _new(self, key: tuple[int, int], shape: Shape, w: NDArray[np.float64]) -> F32:
        # A zeroed padded buffer for a level; returns the view of its interior, all of the
        # stored channels (the spare ones hold zeros, or the validity of masked layouts, and
        # ride along: whole rows of a level are then contiguous, so numpy's loops are long).
        P, H, W = shape
        off = self._offsets.get(key)
        if self._keep is not None:
            shape_k = (P, H + 2, W + 2, self._stride)
            name = f"level{key}"
            buf = self._keep.get(name)
            if buf is None or buf.shape != shape_k:
                buf = self._keep[name] = np.zeros(shape_k, np.float32)
        elif off is None or self._store is None:
            buf = np.zeros((P, H + 2, W + 2, self._stride), np.float32)
        else:
            n = P * (H + 2) * (W + 2)
            buf = self._store[off : off + n].reshape(P, H + 2, W + 2, self._stride)
        self._buf[key] = buf
        inner = buf[:, 1:-1, 1:-1]
        self._lv[key] = (inner, w)
        return inner

    def level(self, a: int, b: int) -> tuple[F32, NDArray[np.float64]]:
        """Level (a, b): its (P, H, W, C') texels (a view) and broadcastable solid angles."""
        key = (a, b)
        if key in self._lv:
            return self._lv[key]
        if self.latlong:
            # (a, b) from (a - 1, b) by halving the columns, (0, b) from (0, b - 1) by halving
            # the rows; restricted levels (symmetric plans) make (a, b), a, b > 0, from
            # (a, b - 1) instead (the two halvings commute), so that no full-width level
            # (0, b) is built only to be narrowed.
            if a > 0 and not (b > 0 and self._rows is not None):
                data, w = self.level(a - 1, b)
                P, H, W, C = data.shape
                ws = 2.0 * w  # (1, H, 1): the rows' solid angles
                nxt = self._new(key, (P, H, W // 2), ws)
                aspect = self.shape0[2] / (2.0 * self.shape0[1])
                runs = _polar_bands(H, a - b, aspect) if self._rows is None else self._runs(key, H)
                pair = _pair_mean(C)

                def u_halve(part: list[slice]) -> None:
                    for rs in part:
                        # Texel pairs as rows of 2 C floats times a (2 C, C) matrix: one long
                        # loop per row instead of numpy's C-float inner loops.
                        x = data[:, rs].reshape(P, -1, W // 2, 2 * C)
                        np.matmul(x, pair, out=nxt[:, rs])

                _in_parts(u_halve, runs, P * W * C)
                return nxt, ws
            data, w = self.level(a, b - 1)
            cols = False
        else:
            data, w = self.level(a - 1, b - 1)
            cols = True
        P, H, W, C = data.shape
        shape = (P, H // 2, W // 2 if cols else W)
        ws = _halve_weights(w, True, cols)
        nxt = self._new(key, shape, ws)

        # Each run of rows to compute from the twice as many rows it is made of (all rows,
        # unless the levels of a lat-long source are restricted).
        def halve(part: list[slice]) -> None:
            for rs in part:
                r2 = slice(2 * rs.start, 2 * rs.stop)
                _weighted_halve(data[:, r2], w[:, r2], ws[:, rs], True, cols, nxt[:, rs])

        _in_parts(halve, self._runs(key, shape[1]), 2 * P * W * C)
        return nxt, ws

    def _runs(self, key: tuple[int, int], h: int) -> list[slice]:
        """The runs of rows of level ``key`` (``h`` rows) to compute."""
        if self._rows is None:
            return [slice(0, h)]
        need = self._rows.get(key)
        if need is None:
            return []
        edge = np.flatnonzero(np.diff(np.concatenate([[False], need, [False]]).astype(np.int8)))
        return [slice(int(i), int(j)) for i, j in zip(edge[0::2], edge[1::2], strict=True)]

    def padded(self, a: int, b: int) -> tuple[F32, Shape]:
        """Level (a, b) with its seamless border, as (P * (H+2) * (W+2), C') and (P, H, W)."""
        key = (a, b)
        if key not in self._pad:
            data, w = self.level(a, b)
            if key not in self._buf:  # level 0, not copied yet
                inner = self._new(key, self.shape0, w)

                def copy(part: list[slice]) -> None:
                    for rs in part:
                        inner[:, rs] = data[:, rs]

                _in_parts(copy, [slice(0, data.shape[1])], data.shape[0] * data.shape[2])
            pad = self._buf[key]
            P, H, W, _ = data.shape
            shape = (P, H, W)
            c2 = self._stride
            if self.masked:
                pad[:, 1:-1, 1:-1, self.channels] = w > 0
            inner = pad[:, 1:-1, 1:-1]
            ext = np.zeros((3, c2), np.float32)  # "no data", north pole, south pole
            if self.latlong:
                # Wrap in u; beyond the first (last) row lies the pole (see LatLongLayout._pad).
                ext[1] = inner[0, 0].mean(axis=0)
                ext[2] = inner[0, -1].mean(axis=0)
                pad[:, 0, :] = ext[1]
                pad[:, -1, :] = ext[2]
                # (only the rows computed: the pad columns of the others would fault in
                # pages of the level that are never read)
                for rs in self._runs(key, H) if self._rows is not None else [slice(0, H)]:
                    r = slice(rs.start + 1, rs.stop + 1)
                    pad[:, r, 0] = pad[:, r, W]
                    pad[:, r, -1] = pad[:, r, 1]
            else:
                # The interior of a pad table is the texel itself (or "no data", where the
                # texels are zero already); only the border ring needs filling.
                # (Read from the padded buffer itself: the interior view is not contiguous.)
                whole = pad.reshape(-1, c2)
                n = len(whole)
                ring = _padded_ring(self.geo.name, shape)
                for sl, table in zip(_RING, ring, strict=True):
                    pad[sl] = _ext_take(whole, ext, n, table)
            if self.geo.name == "cube":
                # GL_TEXTURE_CUBE_MAP_SEAMLESS: the missing corner is the mean of the other 3.
                for j, dj in ((0, 1), (H + 1, -1)):
                    for i, di in ((0, 1), (W + 1, -1)):
                        pad[:, j, i] = (
                            pad[:, j + dj, i] + pad[:, j, i + di] + pad[:, j + dj, i + di]
                        ) / np.float32(3.0)
            self._pad[key] = (pad.reshape(-1, c2), shape)
        return self._pad[key]


class _Taps:
    """Bilinear taps into the source's padded levels (shapes only; see :class:`_Levels`).

    Level (a, b) is (P, H >> b, W >> a) (a == b except for lat-long), stored padded as
    P * (H'+2) * (W'+2) rows. Every level the source can have gets a fixed first row
    (``offsets``) in one concatenated array of ``total`` rows; ``used`` lists those tapped
    so far (in order of first use). Masked layouts also need the validity of each padded
    texel (from a zero source's levels) for normalised convolution.
    """

    def __init__(self, geo: Layout, shape: Shape) -> None:
        self.geo = geo
        self.shape0 = shape
        self.latlong = geo.name == "latlong"
        P, H, W = shape
        self.max_v = _halvings(H) if self.latlong else min(_halvings(H), _halvings(W))
        self.max_u = _halvings(W) if self.latlong else self.max_v
        self.offsets = _level_offsets(self.latlong, shape, self.max_u, self.max_v)
        #: Each level's index in ``offsets`` (whose order is that of the first rows).
        self.key_id = {key: i for i, key in enumerate(self.offsets)}
        self.keys = list(self.offsets)
        #: (a, b) -> level id (-1: no such level); per level id: 2^-a, 2^-b, W, H (float32),
        #: padded row and plane (int32) and first row (int32) of its padded texels.
        ids = np.full((self.max_u + 1, self.max_v + 1), -1, np.int16)
        for (a, b), i in self.key_id.items():
            ids[a, b] = i
        self.id_table = ids
        sh = [self.level_shape(a, b) for a, b in self.keys]
        self.t_inv_a = np.array([1.0 / (1 << a) for a, _ in self.keys], np.float32)
        self.t_inv_b = np.array([1.0 / (1 << b) for _, b in self.keys], np.float32)
        self.t_w = np.array([w_ for _, _, w_ in sh], np.float32)
        self.t_h = np.array([h_ for _, h_, _ in sh], np.float32)
        self.t_row = np.array([w_ + 2 for _, _, w_ in sh], np.int32)
        self.t_plane = np.array([(h_ + 2) * (w_ + 2) for _, h_, w_ in sh], np.int32)
        self.t_off = np.array([self.offsets[k] for k in self.keys], np.int64)
        self.t_off32 = self.t_off.astype(np.int32)  # (bilinear taps are int32)
        self.total = _level_rows(shape, self.offsets)
        self.used: dict[tuple[int, int], None] = {}
        self._valid: _Levels | None = None
        self._valid_flat: F32 | None = None
        self._valid_done: set[tuple[int, int]] = set()

    def level_shape(self, a: int, b: int) -> Shape:
        P, H, W = self.shape0
        return (P, H >> b, W >> a)

    def offset(self, a: int, b: int) -> int:
        key = (a, b)
        self.used[key] = None
        return self.offsets[key]

    def bilinear_at(
        self,
        lev: NDArray[np.int16],
        p: NDArray[np.intp],
        x: F32,
        y: F32,
        scale: F32,
        out: _Tapped,
        used: NDArray[np.bool_] | None = None,
        place: _Placed | None = None,
    ) -> None:
        """Seamless bilinear taps (n, 4) and weights (n, 4) (times ``scale`` (n,)) into ``out``
        at level-0 coordinates, each point on its own level ``lev`` (n,) (level ids, see
        ``id_table``; per-point level constants, so no grouping by level). Levels of the
        points where ``used`` (default: all) are recorded in ``self.used``. ``place`` (n,)
        each, if given, gets each point's box id (level id * planes + plane), and the padded
        row and column of its first tap."""
        lev_i = lev.astype(np.intp)  # (one conversion for the table look-ups below)
        xs = x * np.take(self.t_inv_a, lev_i) - np.float32(0.5)
        ys = y * np.take(self.t_inv_b, lev_i) - np.float32(0.5)
        w_l = np.take(self.t_w, lev_i)
        h_l = np.take(self.t_h, lev_i)
        x0 = np.floor(xs)
        np.clip(x0, -1, w_l - 1, out=x0)
        y0 = np.floor(ys)
        np.clip(y0, -1, h_l - 1, out=y0)
        fx = np.subtract(xs, x0, out=xs)
        np.clip(fx, 0.0, 1.0, out=fx)
        fy = np.subtract(ys, y0, out=ys)
        np.clip(fy, 0.0, 1.0, out=fy)
        if self.latlong:
            # Between the first row's centres and the pole (half a texel) interpolate towards
            # the pole value; likewise at the bottom.
            top, bot = y0 < 0, y0 >= h_l - 1
            if top.any():
                fy[top] = np.clip(2.0 * fy[top] - 1.0, 0.0, 1.0)
            if bot.any():
                fy[bot] = np.clip(2.0 * fy[bot], 0.0, 1.0)
        row = np.take(self.t_row, lev_i)
        base = y0.astype(np.int32)
        if place is not None:
            np.add(base, 1, out=place[1])
            np.add(x0, 1, out=place[2], casting="unsafe")
            np.multiply(lev, self.shape0[0], out=place[0])
            np.add(place[0], p.astype(np.int16), out=place[0])
        base *= row
        base += x0.astype(np.int32)
        base += row + 1
        base += np.take(self.t_off32, lev_i)
        if self.shape0[0] > 1:
            base += p * np.take(self.t_plane, lev_i)
        gx = np.float32(1.0) - fx
        gy = np.float32(1.0) - fy
        gy *= scale
        fy *= scale
        idx, w = out
        np.copyto(idx[:, 0], base)
        np.add(base, 1, out=idx[:, 1])
        np.add(base, row, out=idx[:, 2])
        np.add(idx[:, 2], 1, out=idx[:, 3])
        np.multiply(gx, gy, out=w[:, 0])
        np.multiply(fx, gy, out=w[:, 1])
        np.multiply(gx, fy, out=w[:, 2])
        np.multiply(fx, fy, out=w[:, 3])
        hit = np.bincount(lev if used is None else lev[used], minlength=len(self.keys))
        for i in np.flatnonzero(hit).tolist():
            self.used[self.keys[i]] = None

    def validity(self, idx: NDArray[np.int32]) -> F32:
        """1 where a tap holds data, 0 where not (masked layouts)."""
        if self._valid is None or self._valid_flat is None:
            zero = np.zeros(self.geo.array_shape(self.shape0) + (1,), np.float32)
            self._valid = _Levels(MAP_TYPES[self.geo.name](zero))
            self._valid_flat = np.zeros(self.total, np.float32)
        for key in self.used:
            if key not in self._valid_done:
                pad, _ = self._valid.padded(*key)
                off = self.offsets[key]
                self._valid_flat[off : off + len(pad)] = pad[:, 1]
                self._valid_done.add(key)
        return self._valid_flat[idx]

    def finish(self, idx: NDArray[np.int32], w: F32, p: NDArray[np.intp], x: F32, y: F32) -> None:
        """Normalised convolution for a masked source (weights over the taps holding data
        sum to 1; where none does, the nearest texel with data), in place."""
        if not self.geo.masked:
            return
        w *= self.validity(idx)
        wsum = np.einsum("nk->n", w)  # (not w.sum(axis=1): slow along a short axis)
        good = wsum > 1e-6
        w /= np.where(good, wsum, np.float32(1.0))[:, None]
        if not good.all():
            bad = np.flatnonzero(~good)
            w[bad] = 0.0
            w[bad, 0] = 1.0
            idx[bad, 0] = self.nearest(p[bad], x[bad], y[bad])

    def nearest(self, p: NDArray[np.intp], x: F32, y: F32) -> NDArray[np.int32]:
        """Tap of the level-0 texel holding each point (the nearest one with data if masked)."""
        P, H, W = self.shape0
        i = np.clip(np.floor(x).astype(np.intp), 0, W - 1)
        j = np.clip(np.floor(y).astype(np.intp), 0, H - 1)
        near = self.geo.nearest_valid(self.shape0)[p, j + 1, i + 1]
        pp, rem = np.divmod(near, H * W)
        jj, ii = np.divmod(rem, W)
        return self.offset(0, 0) + pp * ((H + 2) * (W + 2)) + (jj + 1) * (W + 2) + ii + 1


#: Rows of a lat-long map or cube face summed at a time for its mean radiance.
_MEAN_ROWS = 128

#: Floats a part of a level's rows should hold at least before it gets its own thread.
_PART_FLOATS = 1 << 16


def _in_parts(fn: Callable[[list[slice]], None], runs: Sequence[slice], row_floats: int) -> None:
    """``fn`` over the row runs ``runs``, cut into parts of nearly equal rows that run on
    worker threads (:mod:`._parallel`); ``row_floats``: the floats one row reads."""
    nt = _parallel.threads()
    min_rows = max(1, _PART_FLOATS // max(row_floats, 1))
    parts = _parallel.split_runs(runs, nt, min_rows)
    _parallel.run([functools.partial(fn, part) for part in parts])


@functools.lru_cache(maxsize=8)
def _pair_sum(c: int) -> F32:
    """(2c, c): the sum of two texels of c channels each, side by side in a row."""
    m = 2.0 * _pair_mean(c)
    m.setflags(write=False)
    return m


@functools.lru_cache(maxsize=8)
def _pair_mean(c: int) -> F32:
    """(2c, c): the mean of two texels of c channels each, side by side in a row."""
    m = np.zeros((2 * c, c), np.float32)
    m[np.arange(c), np.arange(c)] = 0.5
    m[c + np.arange(c), np.arange(c)] = 0.5
    m.setflags(write=False)
    return m


def _parent_rows(
    rows: dict[tuple[int, int], NDArray[np.bool_]],
) -> dict[tuple[int, int], NDArray[np.bool_]]:
    """Lat-long rip-map: the rows ``rows`` asks of each level (a, b), plus the rows of its
    ancestors they are made from ((a, b - 1) for b > 0: twice as many; (a - 1, 0): the same
    rows; see :meth:`_Levels.level`)."""
    need = {k: v.copy() for k, v in rows.items()}
    a_max = max(a for a, _ in need)
    b_max = max(b for _, b in need)
    # Children before parents: (a, b) comes from (a, b - 1), and (a, 0) from (a - 1, 0).
    for b in range(b_max, -1, -1):
        for a in range(a_max, -1, -1):
            mask = need.get((a, b))
            if mask is None or (a, b) == (0, 0):
                continue
            parent, pm = ((a, b - 1), np.repeat(mask, 2)) if b > 0 else ((a - 1, 0), mask)
            cur = need.get(parent)
            need[parent] = pm.copy() if cur is None else cur | pm
    return need


def _polar_bands(H: int, k: int, aspect: float) -> tuple[slice, ...]:
    """Rows of a lat-long level whose u-level can exceed its v-level by k (the rest is never
    read, so it is not computed): the anisotropy step round(lambda_u - max(lambda, 0)) is at
    most round(log2(aspect / sin(theta))), aspect = W / 2H of level 0, so k needs
    sin(theta) <= aspect 2^(0.5 - k); two rows spare."""
    if k <= 0:
        return (slice(0, H),)
    theta = math.asin(min(1.0, aspect * 2.0 ** (0.6 - k)))
    j = min(H, int(math.ceil(theta / math.pi * H)) + 2)
    if 2 * j >= H:
        return (slice(0, H),)
    return (slice(0, j), slice(H - j, H))


def _halvings(n: int) -> int:
    k = 0
    while n % 2 == 0 and n >= 2:
        n //= 2
        k += 1
    return k


def _halve_weights(w: NDArray[np.float64], rows: bool, cols: bool) -> NDArray[np.float64]:
    """Summed solid angles of the pairs of rows and/or columns (broadcastable shapes kept)."""
    if rows and w.shape[1] > 1:
        w = w[:, 0::2] + w[:, 1::2]
    if cols and w.shape[2] > 1:
        w = w[:, :, 0::2] + w[:, :, 1::2]
    return w


def _weighted_halve(
    data: F32, w: NDArray[np.float64], ws: NDArray[np.float64], rows: bool, cols: bool, out: F32
) -> None:
    """Solid-angle-weighted mean over pairs of rows and/or columns of data, into out.

    As sum(a d) with a = w / (the pair's or block's summed w) per texel: one product over
    whole rows, a sum of row pairs, and texel pairs summed by a (2C, C) matrix product (so
    that no numpy loop runs over single texels of C floats).
    """
    P, H, W, C = data.shape
    big = ws
    if rows and big.shape[1] > 1:
        big = np.repeat(big, 2, axis=1)
    if cols and big.shape[2] > 1:
        big = np.repeat(big, 2, axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        a = np.where(big > 0, w / np.where(big > 0, big, 1.0), 0.0).astype(np.float32)
    if a.shape[2] > 1:
        # Per texel: spell the factor out over the channels, so the product runs over rows.
        a = np.repeat(a[..., None], C, axis=-1)
    else:
        a = a[..., None]
    dw = data * a
    r = np.add(dw[:, 0::2], dw[:, 1::2]) if rows else dw
    if cols:
        np.matmul(r.reshape(P, r.shape[1], W // 2, 2 * C), _pair_sum(C), out=out)
    else:
        out[...] = r


#: The border ring of a padded level: rows -1 and H, then columns -1 and W between them.
_RING = (np.s_[:, 0], np.s_[:, -1], np.s_[:, 1:-1, 0], np.s_[:, 1:-1, -1])


@functools.lru_cache(maxsize=16)
def _padded_ring(name: str, shape: Shape) -> tuple[NDArray[np.int64], ...]:
    """The layout's pad ring (:meth:`Layout.pad_ring`) with texel indices turned into indices
    of the padded array (P * (H+2) * (W+2) rows); the negative codes kept."""
    P, H, W = shape
    out = []
    for t in get_layout(name).pad_ring(shape):
        p, rem = np.divmod(np.maximum(t, 0), H * W)
        j, i = np.divmod(rem, W)
        r = np.where(t >= 0, (p * (H + 2) + j + 1) * (W + 2) + i + 1, t)
        r.setflags(write=False)
        out.append(r)
    return tuple(out)


def _ext_take(flat: F32, ext: F32, n: int, table: NDArray[np.int64]) -> F32:
    """Texels named by a pad table: >= 0 a texel of ``flat``, else one of the 3 rows of ``ext``
    (no data, POLE_N, POLE_S)."""
    idx = np.where(table == POLE_N, 1, np.where(table == POLE_S, 2, 0))
    out = np.take(ext, idx, axis=0)
    inner = table >= 0
    out[inner] = np.take(flat, table[inner], axis=0)
    return out
