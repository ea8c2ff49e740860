"""Symmetric resampling plans for lat-long, cube and probe maps (used by :mod:`.convert`).

Both layouts are invariant under the group of 16 maps g = M^f R^k X^m (R: a quarter turn about
+Y, M: the mirror y -> -y, X: the mirror x -> -x; k = 0..3, f, m = 0, 1), which acts on their
texels as index permutations: on a lat-long plane (H, W) with W % 4 == 0 as a row flip, a
column reversal and a shift of the columns by a multiple of W / 4; on a cube as a permutation
of the faces and one of the eight symmetries of the square on each face (transpose, then
flips). Every level of a mip chain (a lat-long rip-map level whose width is still a multiple of
4) inherits the same action. Its first 8 elements (m = 0) form the subgroup G8 of the turns and
M.

A conversion between these layouts without rotation is equivariant: the taps of output
texel g t are g applied to the taps of t. So the taps are computed only for a set F of
representative output texels: rectangular blocks, each with the elements (all 16, or G8) whose
images of it cover the output. For a cube: a quarter of a side face (16) and a quadrant of the
+Y face (G8: the face's own symmetries are 8, so no rectangle is an eighth of it); for a
lat-long map: the northern half of the first eighth of the columns (16; the first quarter with
G8 when W % 8 != 0). The probe layouts (:data:`PROBES`, centred on +Z) admit only the two
mirrors X and M, as flips of the image; a conversion takes the elements both layouts admit,
and then the top-left quadrant of a probe output or the northern half of the first half of a
lat-long output's columns, or, on a cube, the top half of +X, the left half of +Y and a
quadrant of +Z and of -Z. Applying the plan:

1. S (n_U, ng, C) per block: for every (level, face) box of source texels that the block's
   taps touch, its ng images, copied by strided slicing (views, flips, transposes; column runs
   with wrap, descending under X, for lat-long);
2. R = M S, one CSR product with ng C right-hand columns (M: a row per texel of the block,
   columns the box texels), which runs several times faster per tap than with C columns;
3. the ng column groups of R written to the images of the block, again by slicing.

Memory: the plan holds F's taps only (about a twelfth of a full plan for a cube).
"""

from __future__ import annotations

import contextlib
import functools
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

try:  # y += A x for a CSR matrix A into a given y (scipy's kernel behind A @ x)
    from scipy.sparse._sparsetools import csr_matvecs as _csr_matvecs
except ImportError:  # pragma: no cover - scipy moved it
    _csr_matvecs = None

from . import _parallel
from .layouts import Layout, Shape, get_layout

F32 = NDArray[np.float32]

#: Bytes of S (or R) handled at a time while copying (a few rows: they stay in the CPU's
#: caches). Measured here, warm, 2 threads: 2 MB pieces beat 0.5 MB ones by about 20 % (fewer
#: numpy calls and GIL hand-overs), 4-8 MB ones are slower again.
_CHUNK_BYTES = 1 << 21

#: An element of the group, (k, f, m): g = M^f R^k X^m (X: the mirror x -> -x).
Element = tuple[int, int, int]
#: The group of 16, in this order: its first 8 elements (m = 0) are the subgroup G8 of the
#: turns and the mirror y -> -y; a block of F names the elements it uses (see :func:`blocks`).
GROUP: tuple[Element, ...] = tuple((k, f, m) for m in (0, 1) for f in (0, 1) for k in range(4))


def group_matrix(k: int, f: int, m: int = 0) -> NDArray[np.float64]:
    """The 3x3 matrix of g = M^f R^k X^m (exact: entries 0, +-1)."""
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k]
    r = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float64)
    my = np.diag([1.0, -1.0 if f else 1.0, 1.0])
    mx = np.diag([-1.0 if m else 1.0, 1.0, 1.0])
    return my @ r @ mx


#: All 16 elements, and the four that fix +Z (the two mirrors y -> -y and x -> -x).
ALL: tuple[int, ...] = tuple(range(len(GROUP)))
MIRRORS: tuple[int, ...] = tuple(GROUP.index((0, f, m)) for m in (0, 1) for f in (0, 1))
#: Square layouts centred on +Z (a -> -a is x -> -x, b -> -b is y -> -y): their texels admit
#: the two mirrors as flips of the image.
PROBES = ("mirrorball", "spheremap", "angular", "octahedral")


def elements(geo: Layout, shape: Shape) -> frozenset[int]:
    """The elements of GROUP (indices) that act on ``shape`` of layout ``geo`` by texel
    permutations (empty: none)."""
    if geo.name == "cube" or (geo.name == "latlong" and shape[2] % 4 == 0):
        return frozenset(ALL)
    if (geo.name in PROBES and shape[1] == shape[2]) or geo.name == "latlong":
        return frozenset(MIRRORS)  # (lat-long widths 2 mod 4: no quarter turn)
    return frozenset()


# -- the action of G on texel indices, found from the layouts' own maps -------------------------
def _texel_map(geo: Layout, shape: Shape, g: NDArray[np.float64]):  # type: ignore[no-untyped-def]
    """For every texel (p, j, i) of ``shape``: the texel holding g d(p, j, i)."""
    pp, jj, ii, maps = _texel_maps(geo.name, tuple(shape))
    p2, j2, i2 = maps[GROUP.index(_element(g))]
    return pp, jj, ii, p2, j2, i2


def _element(g: NDArray[np.float64]) -> Element:
    for e in GROUP:
        if np.array_equal(group_matrix(*e), g):
            return e
    raise ValueError("not an element of the group")  # pragma: no cover


@functools.cache
def _texel_maps(name: str, shape: Shape):  # type: ignore[no-untyped-def]
    """:func:`_texel_map` for every element of G at once (one direction <-> texel round)."""
    geo = get_layout(name)
    P, H, W = shape
    grid = np.meshgrid(np.arange(P), np.arange(H), np.arange(W), indexing="ij")
    pp, jj, ii = (a.ravel() for a in grid)
    d, _ = geo.texel_to_dir(pp, (ii + 0.5).astype(np.float64), (jj + 0.5).astype(np.float64), shape)
    n = len(pp)
    turned = np.concatenate([d @ group_matrix(*e).T for e in GROUP])
    p2, x2, y2 = geo.dir_to_texel(turned, shape)
    p2 = np.broadcast_to(np.asarray(p2, np.intp), (len(turned),))
    i2 = np.floor(x2).astype(np.intp) % W
    j2 = np.clip(np.floor(y2).astype(np.intp), 0, H - 1)
    maps = [
        (p2[m * n : (m + 1) * n], j2[m * n : (m + 1) * n], i2[m * n : (m + 1) * n])
        for m in range(len(GROUP))
    ]
    return pp, jj, ii, maps


#: How g moves lat-long texels: (flip, q, rev), see :func:`latlong_action`.
LatLongAction = tuple[bool, int, bool]


def latlong_action(g: Element) -> LatLongAction:
    """(flip, q, rev): texel (j, i) of a lat-long (H, W), W % 4 == 0, goes to
    (H - 1 - j if flip else j, (i' + q W / 4) mod W) with i' = W - 1 - i if rev else i.
    From a table (found by :func:`derive_latlong_action`; a test checks the two agree)."""
    return _LATLONG_ACTIONS[GROUP.index(g)]


def derive_latlong_action(g: Element) -> LatLongAction:
    """:func:`latlong_action` found from the layout's own direction <-> texel maps."""
    shape = (1, 4, 16)
    _, jj, ii, _, j2, i2 = _texel_map(get_layout("latlong"), shape, group_matrix(*g))
    flip = bool(j2[0] != jj[0])
    rev = bool(i2[1] != (i2[0] + 1) % 16)
    base = 15 - ii if rev else ii
    q = int(((i2 - base) % 16)[0]) // 4
    assert np.array_equal(j2, 3 - jj if flip else jj)
    assert np.array_equal(i2, (base + 4 * q) % 16)
    return flip, q, rev


def _action(geo: Layout, g: Element) -> Any:
    """How g moves the texels of layout ``geo`` (lat-long: (flip, q, rev); the others: a
    FaceMap per plane)."""
    if geo.name == "latlong":
        return latlong_action(g)
    return cube_action(g) if geo.name == "cube" else probe_action(g)


def probe_action(g: Element) -> tuple[FaceMap, ...]:
    """For the single plane of a probe layout (:data:`PROBES`): where the mirror g (one of
    :data:`MIRRORS`) takes its texels, as a FaceMap (a test checks it against the layouts'
    direction maps)."""
    k, f, m = g
    if k:
        raise ValueError(f"{g} is not a symmetry of the probe layouts")
    return ((0, False, bool(f), bool(m)),)


#: A symmetry of the square on a face: texel (j, i) -> (j1, i1) = (i, j) if swap else (j, i),
#: then j1 -> n - 1 - j1 if flip_j, i1 -> n - 1 - i1 if flip_i.
FaceMap = tuple[int, bool, bool, bool]  # (face', swap, flip_j, flip_i)


def cube_action(g: Element) -> tuple[FaceMap, ...]:
    """For each face p of a cube: where g = M^f R^k X^m takes its texels, as a FaceMap. From
    a table (found by :func:`derive_cube_action`; a test checks the two agree)."""
    return _CUBE_ACTIONS[GROUP.index(g)]


def derive_cube_action(g: Element) -> tuple[FaceMap, ...]:
    """:func:`cube_action` found from the layout's own direction <-> texel maps."""
    n = 4
    pp, jj, ii, p2, j2, i2 = _texel_map(get_layout("cube"), (6, n, n), group_matrix(*g))
    shape = (6, n, n)
    pp, jj, ii = pp.reshape(shape), jj.reshape(shape), ii.reshape(shape)
    p2, j2, i2 = p2.reshape(shape), j2.reshape(shape), i2.reshape(shape)
    maps = []
    for p in range(6):
        # Texel (0, 0) goes to a corner, which gives the flips; stepping along i moves j'
        # when the symmetry swaps the axes. Then check the whole face.
        swap = bool(j2[p, 0, 1] != j2[p, 0, 0])
        fj, fi = bool(j2[p, 0, 0] == n - 1), bool(i2[p, 0, 0] == n - 1)
        a, b = (ii[p], jj[p]) if swap else (jj[p], ii[p])
        a = n - 1 - a if fj else a
        b = n - 1 - b if fi else b
        face = int(p2[p, 0, 0])
        if not ((p2[p] == face).all() and np.array_equal(a, j2[p]) and np.array_equal(b, i2[p])):
            raise AssertionError("no symmetry of the square matches")  # pragma: no cover
        maps.append((face, swap, fj, fi))
    return tuple(maps)


# The actions of g = (k, f, m) in GROUP order (derive_*_action, written out: deriving them costs
# a few ms on every first conversion of a process).
_LATLONG_ACTIONS: tuple[LatLongAction, ...] = tuple(
    (flip, q, rev) for rev in (False, True) for flip in (False, True) for q in (0, 3, 2, 1)
)
# Cube: per element, per face p, "face' swap flip_j flip_i" as four digits.
_CUBE_TABLE = """
0000 1000 2000 3000 4000 5000
5000 4000 2110 3101 0000 1000
1000 0000 2011 3011 5000 4000
4000 5000 2101 3110 1000 0000
0010 1010 3010 2010 4010 5010
5010 4010 3100 2111 0010 1010
1010 0010 3001 2001 5010 4010
4010 5010 3111 2100 1010 0010
1001 0001 2001 3001 4001 5001
4001 5001 2100 3111 0001 1001
0001 1001 2010 3010 5001 4001
5001 4001 2111 3100 1001 0001
1011 0011 3011 2011 4011 5011
4011 5011 3110 2101 0011 1011
0011 1011 3000 2000 5011 4011
5011 4011 3101 2110 1011 0011
"""
_CUBE_ACTIONS: tuple[tuple[FaceMap, ...], ...] = tuple(
    tuple((int(t[0]), t[1] == "1", t[2] == "1", t[3] == "1") for t in line.split())
    for line in _CUBE_TABLE.split("\n")
    if line
)


#: Taps handled at a time (their temporaries stay small).
_PLACE_CHUNK = 1 << 14

#: Where taps lie, one entry per group of four taps (per tap for nearest filtering): box id
#: (level id * planes + plane) (n, q) int16, padded row (n, q) int32, padded column (n, q) int32.
Place = tuple[NDArray[np.int16], NDArray[np.int32], NDArray[np.int32]]


def place_rows(place: Place, rows: slice, j: int | None = None) -> Place:
    """Rows ``rows`` of ``place`` (and only its group ``j`` of taps, if given)."""
    if j is None:
        return (place[0][rows], place[1][rows], place[2][rows])
    return (place[0][rows, j], place[1][rows, j], place[2][rows, j])


def _scale(mean_src: NDArray[np.float64], mean_dst: NDArray[np.float64], limit: float) -> F32:
    """Per channel mean_src / mean_dst, float32; 1 where that is not finite or changes by
    ``limit`` or more (signed or near-zero data)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.asarray(mean_src, np.float64) / mean_dst
    ok = np.isfinite(scale) & (np.abs(scale - 1.0) < limit)
    return np.where(ok, scale, 1.0).astype(np.float32)


#: Per box id, the least and the greatest (row, column) read, (n_ids, 2) int64 each.
Bounds = tuple[NDArray[np.int64], NDArray[np.int64]]


def merge_bounds(a: Bounds | None, b: Bounds | None) -> Bounds | None:
    """The bounds of both (exact: the same whatever the order)."""
    if a is None or b is None:
        return a if b is None else b
    return np.minimum(a[0], b[0]), np.maximum(a[1], b[1])


def tap_bounds(n_ids: int, w: F32, place: Place) -> Bounds:
    """Per box id, the least and the greatest (row, column) that the taps with nonzero
    weights w (n, k) read, (n_ids, 2) each (-1 where none); ``place``: (box id, row, column)
    (n, q) of the first tap of each group of four (q = k / 4; for k = 1, of the tap). A quad
    t, t + 1, t + R, t + R + 1 is bounded by its first tap and one step down and right."""
    lo = np.full((n_ids, 2), np.iinfo(np.int64).max, np.int64)
    hi = np.full((n_ids, 2), -1, np.int64)
    step = 1 if w.shape[1] % 4 == 0 else 0
    nonzero = np.ascontiguousarray(w != 0)
    if step:
        nonzero = nonzero.view(np.uint32)  # (n, k / 4): a quad's four flags at once
    g_all, r_all, c_all = place
    for c0 in range(0, len(w), _PLACE_CHUNK):
        sl = slice(c0, c0 + _PLACE_CHUNK)
        for j in range(g_all.shape[1]):
            used = nonzero[sl, j] != 0
            # (ufunc.at runs its fast loop only for matching dtypes: intp and int64)
            g = g_all[sl, j].compress(used).astype(np.intp)
            r = r_all[sl, j].compress(used).astype(np.int64)
            c = c_all[sl, j].compress(used).astype(np.int64)
            np.minimum.at(lo[:, 0], g, r)
            np.minimum.at(lo[:, 1], g, c)
            np.maximum.at(hi[:, 0], g, r + step)
            np.maximum.at(hi[:, 1], g, c + step)
    return lo, hi


def _columns(
    taps: NDArray[np.int32],
    place: Place,
    first: NDArray[np.int64],
    lo: NDArray[np.int64],
    hi: NDArray[np.int64],
) -> None:
    """Replace the taps (n, k) by their columns: ``first`` (the box's first column) + the
    place in the box (row-major); the four of a quad are c, c + 1, c + b, c + b + 1 (b the
    box's width)."""
    width = (hi[:, 1] - lo[:, 1] + 1).astype(np.int32)
    base = (first - lo[:, 0] * width - lo[:, 1]).astype(np.int64)
    quads = taps.shape[1] % 4 == 0
    g_all, r_all, c_all = place
    for c0 in range(0, len(taps), _PLACE_CHUNK):
        sl = slice(c0, c0 + _PLACE_CHUNK)
        part = taps[sl]
        for j in range(g_all.shape[1]):
            q = 4 * j if quads else j
            g = g_all[sl, j]
            bw = np.take(width, g)
            col = np.take(base, g) + r_all[sl, j] * bw.astype(np.int64) + c_all[sl, j]
            part[:, q] = col
            if quads:
                part[:, q + 1] = col + 1
                part[:, q + 2] = col + bw
                part[:, q + 3] = col + bw + 1


def _omega_blocks(omega: NDArray[np.float64], shape: Shape, bl: tuple[Block, ...]) -> F32:
    """Solid angle of the texels of the blocks (in :func:`block_rows` order) over the sum of
    all, float32; ``omega`` broadcastable to ``shape`` ((1, H, 1) lat-long, (1, N, N) cube)."""
    P, H, W = shape
    om = np.asarray(omega)
    total = float(om.sum()) * (P * H * W / om.size)
    parts = []
    for p, j0, j1, i0, i1, _ in bl:
        part = om[p if om.shape[0] > 1 else 0]
        part = part[j0:j1] if part.shape[0] > 1 else part
        part = part[:, i0:i1] if part.shape[1] > 1 else part
        parts.append(np.broadcast_to(part, (j1 - j0, i1 - i0)).reshape(-1))
    return (np.concatenate(parts) / total).astype(np.float32)


def _buffer(buffers: dict[str, np.ndarray], name: str, shape: tuple[int, ...]) -> F32:
    """A float32 array of ``shape`` kept in ``buffers`` under ``name`` (contents undefined)."""
    buf = buffers.get(name)
    if buf is None or buf.shape != shape:
        buf = buffers[name] = np.empty(shape, np.float32)
    return buf


def _plane_rows(shape: Shape) -> int:
    P, H, W = shape
    return P * (H + 2) * (W + 2)


def face_view(a: np.ndarray, m: FaceMap) -> np.ndarray:
    """A view V of face ``m[0]`` of ``a`` (P, n, n, ...) with V[j, i] = a[T(j, i)]."""
    face, swap, fj, fi = m
    v = a[face]
    if fj:
        v = v[::-1]
    if fi:
        v = v[:, ::-1]
    return v.swapaxes(0, 1) if swap else v


# -- representative output blocks -----------------------------------------------------------------
#: (face, j0, j1, i0, i1, elems): rows j0..j1-1, columns i0..i1-1 of face ``face``, whose
#: images under the elements ``elems`` (indices into GROUP) are written from it.
Block = tuple[int, int, int, int, int, tuple[int, ...]]
_G8 = tuple(range(8))


def blocks(geo: Layout, shape: Shape, group: frozenset[int]) -> tuple[Block, ...] | None:
    """Rectangular blocks of output texels whose images under (a subgroup of) ``group``
    cover ``shape``; None if there are none."""
    P, H, W = shape
    if len(group) < len(GROUP):
        if not set(MIRRORS) <= group:
            return None
        if geo.name == "latlong":  # the northern half of the first half of the columns
            return ((0, 0, (H + 1) // 2, 0, W // 2, MIRRORS),)
        if geo.name in PROBES:  # the top-left quadrant
            return ((0, 0, (H + 1) // 2, 0, (W + 1) // 2, MIRRORS),)
        if geo.name == "cube":
            # X swaps +-X and flips the columns of +-Y, +-Z; M swaps +-Y and flips the rows
            # of +-X, +-Z: the top half of +X, the left half of +Y, a quadrant of +Z and -Z.
            h = (H + 1) // 2
            return (
                (0, 0, h, 0, W, MIRRORS),
                (2, 0, H, 0, h, MIRRORS),
                (4, 0, h, 0, h, MIRRORS),
                (5, 0, h, 0, h, MIRRORS),
            )
        return None
    if geo.name == "cube":
        h = (H + 1) // 2
        # A quarter of a side face (-Z; the two mirrors give the other quarters, the turns
        # the other faces; all 16 elements) and a quadrant of +Y (the turns give the other
        # three, the mirror y -> -y the -Y face; G8: a rectangle cannot be an eighth of a face,
        # whose own symmetries are 8). Both look away from u = 0, so that their source boxes
        # do not straddle the lat-long seam.
        return ((5, 0, h, 0, h, ALL), (2, 0, h, 0, h, _G8))
    if W % 8 == 0:  # the first eighth of the columns (its mirror image x -> -x the last)
        return ((0, 0, (H + 1) // 2, 0, W // 8, ALL),)
    return ((0, 0, (H + 1) // 2, 0, W // 4, _G8),)


def plan_blocks(
    src: Layout, src_shape: Shape, dst: Layout, dst_shape: Shape
) -> tuple[Block, ...] | None:
    """:func:`blocks` of the output under the elements both layouts admit (None: no plan)."""
    return blocks(dst, dst_shape, elements(src, src_shape) & elements(dst, dst_shape))


def block_rows(shape: Shape, bl: tuple[Block, ...]) -> NDArray[np.intp]:
    """Flat texel indices (row-major over (P, H, W)) of the blocks, in order."""
    P, H, W = shape
    parts = []
    for p, j0, j1, i0, i1, _ in bl:
        jj = np.arange(j0, j1, dtype=np.intp)[:, None] * W + (p * H * W)
        parts.append((jj + np.arange(i0, i1, dtype=np.intp)[None, :]).ravel())
    return np.concatenate(parts)


# -- the plan -------------------------------------------------------------------------------------
class SymPlan:
    """The taps of the representative texels F, and how to spread them over the output.

    ``boxes``: (key, face, r0, r1, c0, c1, first, b) boxes of padded source texels (rows
    r0..r1-1, columns c0..c1-1 of face ``face`` of padded level ``key``), one per level, face
    and block ``b`` of F that tap them; their texels are the columns ``first`` ... of block b's
    rows of ``matrix`` (n_F, max n_U) float32 CSR, row-major in the box. Each block has its own
    S, (n_U of the block, ng of the block, C'), and column numbers.
    """

    def __init__(
        self,
        src: Layout,
        dst: Layout,
        dst_shape: Shape,
        level_shapes: dict[tuple[int, int], Shape],
        idx: NDArray[np.int32],
        w: F32,
        place: Place,
        out_blocks: tuple[Block, ...],
        omega: NDArray[np.float64],
        bounds: list[Bounds | None],
    ) -> None:
        #: Layouts whose texels the group moves by face maps (cube, probes), not lat-long.
        self.src_faces = src.name != "latlong"
        self.dst_faces = dst.name != "latlong"
        #: Texels of a probe output outside its disc (set to zero after the product).
        self.dst_invalid: NDArray[np.bool_] | None = None
        if dst.masked:
            self.dst_invalid = ~np.asarray(dst.valid(dst_shape), bool).reshape(-1)
        self.dst_shape = dst_shape
        self.out_blocks = out_blocks
        n_f = len(idx)
        keys = list(level_shapes)  # level ids: positions in ``level_shapes``
        planes = max(sh[0] for sh in level_shapes.values())
        n_ids = len(keys) * planes
        sizes = [(j1 - j0) * (i1 - i0) for _, j0, j1, i0, i1, _ in out_blocks]
        #: Per block: its first row of F, its number of columns (n_U) and of elements (ng).
        self.block_row0 = np.cumsum([0] + sizes).tolist()
        self.n_u: list[int] = []
        self.ng = [len(blk[5]) for blk in out_blocks]
        boxes = []
        # (On one thread, like the taps: see _build_symmetric_plan in convert.py.)
        for bi, size in enumerate(sizes):
            row = self.block_row0[bi]
            sl_b = slice(row, row + size)
            t = idx[sl_b]
            pb = place_rows(place, sl_b)
            # The bounding box, on every level and face, of the texels that the block's taps
            # with nonzero weights read (``bounds``, found while the taps were made) ...
            got = bounds[bi]
            if got is None:  # pragma: no cover - every block has texels
                raise ValueError("no bounds for a block of the plan")
            lo, hi = got[0].copy(), got[1].copy()
            first = np.zeros(n_ids, np.int64)
            has = hi[:, 0] >= 0
            lo[~has], hi[~has] = 0, 0  # no box (only zero-weight taps): any small numbers
            total = 0
            for g in np.flatnonzero(has).tolist():
                r0, c0, r1, c1 = int(lo[g, 0]), int(lo[g, 1]), int(hi[g, 0]) + 1, int(hi[g, 1]) + 1
                key, p = keys[g // planes], g % planes
                boxes.append((key, p, r0, r1, c0, c1, total, bi))
                first[g] = total
                total += (r1 - r0) * (c1 - c0)
            # ... and each tap's column of the block's S: the box's first column plus the
            # tap's place in the box, row-major (written over the taps). Zero-weight taps may
            # lie outside every box: any valid column will do for them.
            _columns(t, pb, first, lo, hi)
            np.clip(t, 0, max(total - 1, 0), out=t)
            self.n_u.append(total)
        col = idx  # ``idx`` holds the columns now
        self.boxes = tuple(boxes)
        self.level_shapes = {k: level_shapes[k] for k in {b[0] for b in boxes}}
        n_cols = max(self.n_u)
        if max(n_cols, idx.size) >= 2**31:
            raise ValueError("conversion too large for one resampling plan (2^31 taps)")
        k_taps = idx.shape[1]
        self.matrix = sp.csr_matrix(
            (w.reshape(-1), col.reshape(-1), np.arange(n_f + 1, dtype=np.int32) * k_taps),
            shape=(n_f, n_cols),
        )
        self.matrix.eliminate_zeros()
        used = sorted({gi for blk in out_blocks for gi in blk[5]})
        self.src_action: dict[int, Any] = {gi: _action(src, GROUP[gi]) for gi in used}
        self.dst_action: dict[int, Any] = {gi: _action(dst, GROUP[gi]) for gi in used}
        # Each output texel once (the last of the (t, g) that write it), with its solid angle
        # over the total: the output's mean radiance is then cover . R, without the output.
        # Solid angles are invariant under the group, so texel g t has t's; only odd sizes
        # (whose middle rows or columns two blocks' images share) need the winners sorted out.
        om_t = _omega_blocks(omega, dst_shape, out_blocks)
        #: Whether the images of F's texels are all distinct (even sizes; odd ones share their
        #: middle rows or columns, which must then be written in order).
        self.disjoint = dst_shape[1] % 2 == 0
        ng_all = len(GROUP)
        # cover (n_F, 16) (a block's columns past its ng are 0); (n_F, 1) when every image of
        # t has t's weight
        cover = om_t[:, None] if self.disjoint else np.repeat(om_t[:, None], ng_all, axis=1)
        if not self.disjoint:
            ids = np.arange(n_f * ng_all, dtype=np.int64).reshape(n_f, ng_all)
            winner = np.empty(dst_shape, np.int64)
            self._spread(ids, winner)
            win_f = np.full((n_f, ng_all), -1, np.int64)
            self._spread(win_f, winner, collect=True)
            cover[win_f != ids] = 0.0
        self.cover = cover
        m = self.matrix
        self.nbytes = int(m.data.nbytes + m.indices.nbytes + m.indptr.nbytes + self.cover.nbytes)
        # Scratch arrays kept between calls (fresh big arrays cost their page faults, a
        # large part of a conversion): S and R (4 channels at most), and the source's levels.
        self._lock = threading.Lock()
        self._buffers: dict[str, np.ndarray] = {}
        #: The pulled-back weights of each block (n_U,) (see apply), made on first use.
        self._pull: list[F32] | None = None
        total_src = sum(_plane_rows(sh) for sh in level_shapes.values())
        self.nbytes += sum(n * g for n, g in zip(self.n_u, self.ng, strict=True)) * 16
        self.nbytes += 16 * total_src
        #: Rows (unpadded) of each source level that the boxes and their images read
        #: (a pole pad row needs the level's first or last row, whose mean it is).
        self.level_rows: dict[tuple[int, int], NDArray[np.bool_]] | None = None
        if not self.src_faces:
            need: dict[tuple[int, int], NDArray[np.bool_]] = {}
            for key, _, r0, r1, *_ in boxes:
                h = level_shapes[key][1]
                mask = need.setdefault(key, np.zeros(h, bool))
                mask[max(r0 - 1, 0) : min(r1 - 1, h)] = True
                if r0 == 0:
                    mask[0] = True
                if r1 == h + 2:
                    mask[h - 1] = True
            for mask in need.values():
                mask |= mask[::-1]  # the mirror y -> -y
            self.level_rows = need
        #: Lat-long levels read as they are, without padding: level 0 (the map itself), when
        #: no box reaches its pole rows.
        self.bare: frozenset[tuple[int, int]] = frozenset()
        if not self.src_faces and (0, 0) in self.level_shapes:
            h = self.level_shapes[(0, 0)][1]
            if all(b[2] >= 1 and b[3] <= h + 1 for b in boxes if b[0] == (0, 0)):
                self.bare = frozenset({(0, 0)})

    @contextlib.contextmanager
    def borrow(self) -> Iterator[dict[str, np.ndarray]]:
        """The plan's scratch arrays (a fresh dict while another thread holds them)."""
        if not self._lock.acquire(blocking=False):
            yield {}
            return
        try:
            yield self._buffers
        finally:
            self._lock.release()

    @property
    def keys(self) -> tuple[tuple[int, int], ...]:
        return tuple(self.level_shapes)

    def _chunks(self, width: int) -> list[tuple[int, int, int, int]]:
        """F's rows a chunk at a time for the CSR product and spreading: (block index, j0, j1,
        first row of F), R's chunk (ng ``width`` floats per row) within _CHUNK_BYTES."""
        chunks = []
        for bi, (_, b0, b1, i0, i1, elems) in enumerate(self.out_blocks):
            ng = len(elems)
            row = self.block_row0[bi]
            step = max(1, _CHUNK_BYTES // ((i1 - i0) * ng * 4 * width))
            for j0 in range(b0, b1, step):
                j1 = min(j0 + step, b1)
                chunks.append((bi, j0, j1, row))
                row += (j1 - j0) * (i1 - i0)
        return chunks

    def apply(
        self,
        levels: dict[tuple[int, int], tuple[np.ndarray, bool]],
        channels: int,
        mean_src: NDArray[np.float64] | None = None,
        max_scale: float = 0.1,
        buffers: dict[str, np.ndarray] | None = None,
    ) -> F32:
        """Resample: ``levels`` maps each key to its level, (P, H+2, W+2, C') float32 padded
        (True) or, for lat-long boxes clear of the pole rows, (P, H, W, C') as it is (False);
        returns the output (n_dst, channels) float32. Given the source's mean radiance
        ``mean_src`` (C,), each channel is scaled so that the output's matches it (unless
        that is a change of ``max_scale`` or more, or not finite).

        The copies into S, the CSR product and the spreading run in parts on
        :func:`._parallel.threads` threads (each part its own rows of S and of the output;
        for odd output sizes, whose blocks' images share texels, the product runs in order).
        """
        width = next(iter(levels.values()))[0].shape[-1]
        nt = _parallel.threads()
        buffers = {} if buffers is None else buffers
        ss = [
            _buffer(buffers, f"s{b}", (n, ng, width))
            for b, (n, ng) in enumerate(zip(self.n_u, self.ng, strict=True))
        ]
        # 1. S: every box's images, a few rows at a time (S's rows stay in the cache).
        units = []
        for box in self.boxes:
            b0, b1, c0, c1 = box[2:6]
            ng = self.ng[box[7]]
            step = max(1, _CHUNK_BYTES // ((c1 - c0) * ng * 4 * width))
            units += [(box, r0, min(r0 + step, b1)) for r0 in range(b0, b1, step)]
        # The power match of even sizes needs pull . sum_g S[:, g] (see _pull): summed per
        # piece while it is in the cache, the pieces added in order after.
        pulled = mean_src is not None and self.disjoint
        sums = np.zeros((len(units), width), np.float64) if pulled else None
        # (Parts take every nt-th piece: pieces of one box cost alike, boxes do not.)
        todo = list(enumerate(units))
        _parallel.run(
            [
                functools.partial(self._fill_s, levels, ss, todo[k::nt], self._pull_weights(), sums)
                if pulled
                else functools.partial(self._fill_s, levels, ss, todo[k::nt])
                for k in range(nt)
            ]
        )
        # 2. R = M S and 3. its column groups to the images of F, chunk by chunk.
        P, H, W = self.dst_shape
        out = np.empty((P, H, W, channels), np.float32)
        flat = out.reshape(-1, channels)
        chunks = self._chunks(width)
        parts = nt if self.disjoint else 1
        # The power match needs the output's mean radiance. Even sizes have it before the
        # product, from S through the pulled-back weights (so the scale rides along with the
        # product); odd ones sum it chunk by chunk (cover . R) and scale the output after.
        full = tiles = None
        if mean_src is not None and sums is not None:
            total = np.zeros(width, np.float64)
            for row in sums:
                total += row
            full = np.ones(width, np.float32)
            full[:channels] = _scale(mean_src, total[:channels], max_scale)
            tiles = {ng: np.tile(full, ng) for ng in set(self.ng)}
        summed = mean_src is not None and full is None
        parts_sums = _parallel.run(
            [
                functools.partial(
                    self._product, ss, out, chunks[k::parts], buffers, f"r{k}", summed, tiles
                )
                for k in range(parts)
            ]
        )
        if self.dst_invalid is not None:
            flat[self.dst_invalid] = 0.0  # (no power there: their solid angle is 0)
        if not summed or mean_src is None:
            return flat
        scale = _scale(mean_src, np.sum(parts_sums, axis=0)[:channels], max_scale)  # in order
        if (scale != 1.0).any():
            # Whole output rows times the scale tiled along them (long numpy loops).
            rows = out.reshape(P * H, W * channels)
            row_tile = np.tile(scale, W)
            _parallel.run(
                [
                    functools.partial(np.multiply, rows[sl], row_tile, out=rows[sl])
                    for sl in _parallel.split(P * H, nt)
                ]
            )
        return flat

    def _pull_weights(self) -> list[F32]:
        """Per block, pull = M_b^T omega (n_U,) float32 (omega: the solid angles of the
        block's texels over the total; every image of a texel of F has its solid angle): the
        output's mean radiance is the sum over blocks of pull . sum_g S[:, g]. Made on first
        use."""
        if self._pull is None:
            pulls = []
            for b, n in enumerate(self.n_u):
                r0, r1 = self.block_row0[b], self.block_row0[b + 1]
                om = np.ascontiguousarray(self.cover[r0:r1, 0])
                pulls.append(np.asarray(self.matrix[r0:r1].T @ om, np.float32)[:n])
            self._pull = pulls
        return self._pull

    def _fill_s(
        self,
        levels: dict[tuple[int, int], tuple[np.ndarray, bool]],
        ss: list[F32],
        units: list[tuple[int, tuple[Any, int, int]]],
        pull: list[F32] | None = None,
        sums: NDArray[np.float64] | None = None,
    ) -> None:
        """Rows r0..r1-1 of each (i, (box, r0, r1)) of ``units``: their images under the
        block's elements into its S; with ``pull``, also sums[i] = pull . sum_g S[:, g] for
        those rows (C',)."""
        width = ss[0].shape[2]
        texel = np.dtype((np.void, 4 * width))  # copy whole texels, not single floats
        for i, ((key, face, b0, _, c0, c1, first, bi), r0, r1) in units:
            s = ss[bi]
            elems = self.out_blocks[bi][5]
            ng = len(elems)
            sv = s.view(texel)[..., 0]
            arr, padded = levels[key]
            a = arr.view(texel)[..., 0]
            pad = 1 if padded else 0
            bw = c1 - c0
            n = (r1 - r0) * bw
            at = first + (r0 - b0) * bw
            for col, gi in enumerate(elems):
                act = self.src_action[gi]
                dst = sv[at : at + n, col].reshape(r1 - r0, bw)
                if self.src_faces:
                    np.copyto(dst, face_view(a, act[face])[r0:r1, c0:c1])
                    continue
                flip, q, rev = act
                wa = a.shape[2] - 2 * pad
                plane = (a[0, ::-1] if flip else a[0])[r0 + pad - 1 : r1 + pad - 1]
                # Padded column c is texel (c - 1) mod wa, moved by g: at most two runs of
                # interior columns (descending ones for the mirror x -> -x).
                if not rev:
                    lo = (c0 - 1 + q * (wa // 4)) % wa
                    n1 = min(bw, wa - lo)
                    np.copyto(dst[:, :n1], plane[:, pad + lo : pad + lo + n1])
                    if n1 < bw:
                        np.copyto(dst[:, n1:], plane[:, pad : pad + bw - n1])
                    continue
                top = (q * (wa // 4) - c0) % wa  # (wa - 1 - (c0 - 1) + q wa / 4) mod wa
                n1 = min(bw, top + 1)
                np.copyto(dst[:, :n1], plane[:, pad + top + 1 - n1 : pad + top + 1][:, ::-1])
                if n1 < bw:
                    n2 = bw - n1
                    np.copyto(dst[:, n1:], plane[:, pad + wa - n2 : pad + wa][:, ::-1])
            if pull is not None and sums is not None:
                s2 = s.reshape(len(s), ng * width)
                got = np.einsum("u,uk->k", pull[bi][at : at + n], s2[at : at + n])
                sums[i] = got.reshape(ng, width).sum(axis=0)

    def _product(
        self,
        ss: list[F32],
        out: F32,
        chunks: list[tuple[int, int, int, int]],
        buffers: dict[str, np.ndarray],
        name: str,
        mean: bool,
        scale: dict[int, F32] | None = None,
    ) -> NDArray[np.float64]:
        """R = M S for ``chunks`` of F's rows, spread to ``out`` (P, H, W, C), times the scale
        if given (``scale[ng]``: the scale tiled ng times, (ng C',)); returns their part of
        the output's mean radiance (cover . R), (C',) float64 (zeros unless ``mean``)."""
        width = ss[0].shape[2]
        channels = out.shape[-1]
        W = self.dst_shape[2]
        ov = out.view(np.dtype((np.void, 4 * channels)))[..., 0]
        m = self.matrix
        total = np.zeros(width, np.float64)
        for bi, j0, j1, row in chunks:
            face, _, _, i0, i1, elems = self.out_blocks[bi]
            ng = len(elems)
            s = ss[bi]
            s2 = s.reshape(len(s), ng * width)
            n = (j1 - j0) * (i1 - i0)
            res = _buffer(buffers, f"{name}:{n}:{ng}", (n, ng * width))
            lo, hi = int(m.indptr[row]), int(m.indptr[row + n])
            if _csr_matvecs is not None:
                res.fill(0.0)
                _csr_matvecs(
                    n,
                    len(s),
                    ng * width,
                    m.indptr[row : row + n + 1] - np.int32(lo),
                    m.indices[lo:hi],
                    m.data[lo:hi],
                    s2.ravel(),
                    res.ravel(),
                )
            else:  # pragma: no cover
                res[...] = m[row : row + n, : len(s)] @ s2
            if mean:
                # cover . R (einsum, not BLAS: see _mean_radiance in convert.py)
                cov = self.cover[row : row + n]
                if self.disjoint:  # every image of t has t's weight
                    part = np.einsum("n,nk->k", cov[:, 0], res).reshape(ng, width).sum(axis=0)
                else:
                    part = np.einsum("ng,ngc->c", cov[:, :ng], res.reshape(n, ng, width))
                total += part
            if scale is not None:
                res *= scale[ng]  # (tiled: one long loop; a broadcast over C' is slow)
            vals = res.reshape(n, ng, width)
            if width != channels:
                vals = np.ascontiguousarray(vals[..., :channels])
            vv = vals.view(np.dtype((np.void, 4 * channels))).reshape(n, ng)
            self._spread_rows(vv, ov, bi, j0, j1, W, False)
        return total

    def _spread(self, vals: np.ndarray, out: np.ndarray, collect: bool = False) -> None:
        """Write ``vals`` (n_F, >= ng) (any item type) to the images of F in ``out``
        (P, H, W); with ``collect``, read them from there instead."""
        W = self.dst_shape[2]
        for bi, (_, b0, b1, i0, i1, _) in enumerate(self.out_blocks):
            row = self.block_row0[bi]
            bw = i1 - i0
            step = max(1, _CHUNK_BYTES // (bw * vals[0].nbytes))
            for j0 in range(b0, b1, step):
                j1 = min(j0 + step, b1)
                n = (j1 - j0) * bw
                part = vals[row : row + n]
                row += n
                self._spread_rows(part, out, bi, j0, j1, W, collect)

    def _spread_rows(
        self, part: np.ndarray, out: np.ndarray, bi: int, j0: int, j1: int, W: int, collect: bool
    ) -> None:
        """Rows j0..j1-1 of block ``bi`` of F: ``part`` (n, >= ng) to (or, with ``collect``,
        from) their images in ``out``."""
        face, _, _, i0, i1, elems = self.out_blocks[bi]
        for col, gi in enumerate(elems):
            act = self.dst_action[gi]
            v = part[:, col].reshape(j1 - j0, i1 - i0)
            if self.dst_faces:
                there = face_view(out, act[face])[j0:j1, i0:i1]
            else:
                flip, q, rev = act
                plane = out[0, ::-1] if flip else out[0]
                if rev:  # i -> (W - 1 - i + q W / 4) mod W: one descending run
                    start = (q * (W // 4) - i1) % W
                    there = plane[j0:j1, start : start + i1 - i0][:, ::-1]
                else:
                    sh = q * (W // 4)
                    there = plane[j0:j1, i0 + sh : i1 + sh]
            if collect:
                v[...] = there
            else:
                there[...] = v
