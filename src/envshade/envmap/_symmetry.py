"""Symmetric resampling plans for lat-long and cube maps (used by :mod:`.convert`).

Both layouts are invariant under the group G of 8 maps g = M^f R^k (R: a quarter turn about
+Y, M: the mirror y -> -y; k = 0..3, f = 0, 1), which acts on their texels as index
permutations: on a lat-long plane (H, W) with W % 4 == 0 as a row flip and a shift of the
columns by a multiple of W / 4; on a cube as a permutation of the faces and one of the eight
symmetries of the square on each face (transpose, then flips). Every level of a mip chain
(a lat-long rip-map level whose width is still a multiple of 4) inherits the same action.

A conversion between these layouts without rotation is equivariant: the taps of output
texel g t are g applied to the taps of t. So the taps are computed only for a set F of
representative output texels (rectangular blocks whose images under G cover the output, an
eighth of it and a little more): half a side face and a quadrant of the +Y face of a cube, the
northern half of the first quarter of the columns of a lat-long map. Applying the plan:

1. S (n_U, 8, C): for every (level, face) box of source texels that F's taps touch, its 8
   images under G, copied by strided slicing (views, flips, transposes; a column take with
   wrap for lat-long);
2. R = M S, one CSR product with 8 C right-hand columns (M: a row per texel of F, columns
   the box texels), which runs several times faster per tap than with C columns;
3. the 8 column groups of R written to the images of the blocks of F, again by slicing.

Memory: the plan holds F's taps only (about an eighth of a full plan).
"""

from __future__ import annotations

import contextlib
import functools
import itertools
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

from .layouts import Layout, Shape, get_layout

F32 = NDArray[np.float32]

#: Bytes of S (or R) handled at a time while copying (to stay within the CPU's caches).
_CHUNK_BYTES = 1 << 19

#: The group, as (k, f): k quarter turns about +Y, then the mirror y -> -y if f.
GROUP: tuple[tuple[int, int], ...] = tuple((k, f) for f in (0, 1) for k in range(4))


def group_matrix(k: int, f: int) -> NDArray[np.float64]:
    """The 3x3 matrix of g = M^f R^k (exact: entries 0, +-1)."""
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k]
    r = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float64)
    m = np.diag([1.0, -1.0 if f else 1.0, 1.0])
    return m @ r


def supported(geo: Layout, shape: Shape) -> bool:
    """Whether G acts on ``shape`` of layout ``geo`` by texel permutations."""
    if geo.name == "cube":
        return True
    return geo.name == "latlong" and shape[2] % 4 == 0


# -- the action of G on texel indices, found from the layouts' own maps -------------------------
def _texel_map(geo: Layout, shape: Shape, g: NDArray[np.float64]):  # type: ignore[no-untyped-def]
    """For every texel (p, j, i) of ``shape``: the texel holding g d(p, j, i)."""
    P, H, W = shape
    grid = np.meshgrid(np.arange(P), np.arange(H), np.arange(W), indexing="ij")
    pp, jj, ii = (a.ravel() for a in grid)
    d, _ = geo.texel_to_dir(pp, (ii + 0.5).astype(np.float64), (jj + 0.5).astype(np.float64), shape)
    p2, x2, y2 = geo.dir_to_texel(d @ g.T, shape)
    i2 = np.floor(x2).astype(np.intp) % W
    j2 = np.clip(np.floor(y2).astype(np.intp), 0, H - 1)
    return pp, jj, ii, np.asarray(p2, np.intp), j2, i2


@functools.cache
def latlong_action(k: int, f: int) -> tuple[bool, int]:
    """(flip, q): texel (j, i) of a lat-long (H, W), W % 4 == 0, goes to
    (H - 1 - j if flip else j, (i + q W / 4) mod W)."""
    shape = (1, 4, 8)
    _, jj, ii, _, j2, i2 = _texel_map(get_layout("latlong"), shape, group_matrix(k, f))
    flip = bool(j2[0] != jj[0])
    q = int(((i2 - ii) % 8)[0]) // 2
    assert np.array_equal(j2, 3 - jj if flip else jj)
    assert np.array_equal(i2, (ii + 2 * q) % 8)
    return flip, q


#: A symmetry of the square on a face: texel (j, i) -> (j1, i1) = (i, j) if swap else (j, i),
#: then j1 -> n - 1 - j1 if flip_j, i1 -> n - 1 - i1 if flip_i.
FaceMap = tuple[int, bool, bool, bool]  # (face', swap, flip_j, flip_i)


@functools.cache
def cube_action(k: int, f: int) -> tuple[FaceMap, ...]:
    """For each face p of a cube: where g = M^f R^k takes its texels, as a FaceMap."""
    n = 4
    pp, jj, ii, p2, j2, i2 = _texel_map(get_layout("cube"), (6, n, n), group_matrix(k, f))
    maps = []
    for p in range(6):
        sel = pp == p
        faces = np.unique(p2[sel])
        assert len(faces) == 1
        for swap, fj, fi in itertools.product((False, True), repeat=3):
            a, b = (ii[sel], jj[sel]) if swap else (jj[sel], ii[sel])
            a = n - 1 - a if fj else a
            b = n - 1 - b if fi else b
            if np.array_equal(a, j2[sel]) and np.array_equal(b, i2[sel]):
                maps.append((int(faces[0]), swap, fj, fi))
                break
        else:  # pragma: no cover - the cube's faces are squares
            raise AssertionError("no symmetry of the square matches")
    return tuple(maps)


def _dot64(w: F32, x: F32) -> NDArray[np.float64]:
    """w (n,) . x (n, C) with float64 sums over blocks of float32 products."""
    n, c = x.shape
    k = 1 << 14
    m = n // k
    total = np.zeros(c, np.float64)
    if m:
        head = np.matmul(w[: m * k].reshape(m, 1, k), x[: m * k].reshape(m, k, c))
        total += head.sum(axis=(0, 1), dtype=np.float64)
    if m * k < n:
        total += (w[m * k :] @ x[m * k :]).astype(np.float64)
    return np.asarray(total)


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
Block = tuple[int, int, int, int, int]  # (face, j0, j1, i0, i1)


def blocks(geo: Layout, shape: Shape) -> tuple[Block, ...]:
    """Rectangular blocks of output texels whose images under G cover ``shape``."""
    P, H, W = shape
    if geo.name == "cube":
        h = (H + 1) // 2
        # Half a side face (-Z; the mirror gives the other half, the turns the other
        # faces) and a quadrant of +Y (the turns give the other three, the mirror -Y). Both
        # look away from u = 0, so that their source boxes do not straddle the lat-long seam.
        return ((5, 0, h, 0, W), (2, 0, h, 0, h))
    return ((0, 0, (H + 1) // 2, 0, W // 4),)


def block_rows(shape: Shape, bl: tuple[Block, ...]) -> NDArray[np.intp]:
    """Flat texel indices (row-major over (P, H, W)) of the blocks, in order."""
    P, H, W = shape
    parts = []
    for p, j0, j1, i0, i1 in bl:
        jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1), indexing="ij")
        parts.append((p * H * W + jj * W + ii).ravel())
    return np.concatenate(parts)


# -- the plan -------------------------------------------------------------------------------------
class SymPlan:
    """The taps of the representative texels F, and how to spread them over the output.

    ``boxes``: (key, face, r0, r1, c0, c1, first) boxes of padded source texels (rows r0..r1-1,
    columns c0..c1-1 of face ``face`` of padded level ``key``), one per level, face and block
    of F that tap them; their texels are the columns ``first`` ... of ``matrix`` (n_F, n_U)
    float32 CSR, row-major in the box.
    """

    def __init__(
        self,
        src: Layout,
        dst: Layout,
        dst_shape: Shape,
        level_shapes: dict[tuple[int, int], Shape],
        offsets: dict[tuple[int, int], int],
        idx: NDArray[np.int32],
        w: F32,
        out_blocks: tuple[Block, ...],
        omega: NDArray[np.float64],
    ) -> None:
        self.src_cube = src.name == "cube"
        self.dst_cube = dst.name == "cube"
        self.dst_shape = dst_shape
        self.out_blocks = out_blocks
        n_f = len(idx)
        keep = w != 0
        keys = [k for k in level_shapes if k in offsets]
        total_src = max(offsets[k] + _plane_rows(level_shapes[k]) for k in keys)
        sizes = [(j1 - j0) * (i1 - i0) for _, j0, j1, i0, i1 in out_blocks]
        col = np.zeros(idx.shape, np.int32)
        boxes = []
        total = 0
        row = 0
        for size in sizes:
            t = idx[row : row + size]
            # Which source texels the block's (nonzero) taps read: their bounding box on every
            # level and face; then each tap's column of the matrix, through a look-up table.
            mark = np.zeros(total_src, bool)
            mark[t[keep[row : row + size]]] = True
            lut = np.empty(total_src, np.int32)  # read only inside the boxes (below)
            for key in keys:
                P, H, W = level_shapes[key]
                off = offsets[key]
                hit = mark[off : off + _plane_rows(level_shapes[key])].reshape(P, H + 2, W + 2)
                rows_hit = np.asarray(hit.any(axis=2))
                cols_hit = np.asarray(hit.any(axis=1))
                for p in np.flatnonzero(rows_hit.any(axis=1)):
                    rr, cc = np.flatnonzero(rows_hit[p]), np.flatnonzero(cols_hit[p])
                    r0, r1, c0, c1 = int(rr[0]), int(rr[-1]) + 1, int(cc[0]), int(cc[-1]) + 1
                    boxes.append((key, int(p), r0, r1, c0, c1, total))
                    n = (r1 - r0) * (c1 - c0)
                    lut_p = lut[off : off + _plane_rows(level_shapes[key])].reshape(P, H + 2, W + 2)
                    lut_p[p, r0:r1, c0:c1] = np.arange(total, total + n, dtype=np.int32).reshape(
                        r1 - r0, c1 - c0
                    )
                    total += n
            np.take(lut, t, out=col[row : row + size])
            row += size
        # Zero-weight taps may lie outside every box: any valid column will do for them.
        np.clip(col, 0, max(total - 1, 0), out=col)
        self.boxes = tuple(boxes)
        self.n_u = total
        self.level_shapes = {k: level_shapes[k] for k in {b[0] for b in boxes}}
        if max(total, idx.size) >= 2**31:
            raise ValueError("conversion too large for one resampling plan (2^31 taps)")
        k_taps = idx.shape[1]
        self.matrix = sp.csr_matrix(
            (w.reshape(-1), col.reshape(-1), np.arange(n_f + 1, dtype=np.int32) * k_taps),
            shape=(n_f, total),
        )
        self.matrix.eliminate_zeros()
        self.src_action: list[Any] = [
            cube_action(k, f) if self.src_cube else latlong_action(k, f) for k, f in GROUP
        ]
        self.dst_action: list[Any] = [
            cube_action(k, f) if self.dst_cube else latlong_action(k, f) for k, f in GROUP
        ]
        # Each output texel once (the last of the (t, g) that write it), with its solid angle
        # over the total: the output's mean radiance is then cover . R, without the output.
        # Solid angles are invariant under G, so texel g t has t's; only odd sizes (whose
        # middle rows or columns two blocks' images share) need the winners sorted out.
        om = np.broadcast_to(omega, dst_shape)
        om_t = om.reshape(-1)[block_rows(dst_shape, out_blocks)] / om.sum()
        cover = np.repeat(om_t[:, None], len(GROUP), axis=1)
        if dst_shape[1] % 2:
            ids = np.arange(n_f * len(GROUP), dtype=np.int64).reshape(n_f, len(GROUP))
            winner = np.empty(dst_shape, np.int64)
            self._spread(ids, winner)
            win_f = np.empty((n_f, len(GROUP)), np.int64)
            self._spread(win_f, winner, collect=True)
            cover[win_f != ids] = 0.0
        self.cover = cover.astype(np.float32).reshape(-1)
        # mean radiance of the output = cover . (M S) = (M^T cover) . S
        pull = self.matrix.T @ cover.astype(np.float32)  # (n_U, 8)
        self.pullback = np.ascontiguousarray(pull, np.float32).reshape(-1)
        m = self.matrix
        self.nbytes = int(
            m.data.nbytes
            + m.indices.nbytes
            + m.indptr.nbytes
            + self.cover.nbytes
            + self.pullback.nbytes
        )
        # Scratch arrays kept between calls (fresh big arrays cost their page faults, a
        # large part of a conversion): S and R (4 channels at most), and the source's levels.
        self._lock = threading.Lock()
        self._buffers: dict[str, np.ndarray] = {}
        self.nbytes += self.n_u * len(GROUP) * 16 + 24 * total_src
        #: Rows (unpadded) of each source level that the boxes and their images read
        #: (a pole pad row needs the level's first or last row, whose mean it is).
        self.level_rows: dict[tuple[int, int], NDArray[np.bool_]] | None = None
        if not self.src_cube:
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
        if not self.src_cube and (0, 0) in self.level_shapes:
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
        that is a change of ``max_scale`` or more, or not finite)."""
        width = next(iter(levels.values()))[0].shape[-1]
        texel = np.dtype((np.void, 4 * width))  # copy whole texels, not single floats
        ng = len(GROUP)
        buffers = {} if buffers is None else buffers
        s = _buffer(buffers, "s", (self.n_u, ng, width))
        sv = s.view(texel)[..., 0]
        for key, face, b0, b1, c0, c1, first in self.boxes:
            arr, padded = levels[key]
            a = arr.view(texel)[..., 0]
            pad = 1 if padded else 0
            bw = c1 - c0
            # A few rows at a time, all 8 images: S's rows stay in the cache meanwhile.
            step = max(1, _CHUNK_BYTES // (bw * ng * 4 * width))
            for r0 in range(b0, b1, step):
                r1 = min(r0 + step, b1)
                n = (r1 - r0) * bw
                at = first + (r0 - b0) * bw
                for gi, act in enumerate(self.src_action):
                    dst = sv[at : at + n, gi].reshape(r1 - r0, bw)
                    if self.src_cube:
                        np.copyto(dst, face_view(a, act[face])[r0:r1, c0:c1])
                        continue
                    flip, q = act
                    wa = a.shape[2] - 2 * pad
                    plane = (a[0, ::-1] if flip else a[0])[r0 + pad - 1 : r1 + pad - 1]
                    # Padded column c is texel (c - 1) mod wa, turned by q quarters: at
                    # most two runs of interior columns.
                    lo = (c0 - 1 + q * (wa // 4)) % wa
                    n1 = min(bw, wa - lo)
                    np.copyto(dst[:, :n1], plane[:, pad + lo : pad + lo + n1])
                    if n1 < bw:
                        np.copyto(dst[:, n1:], plane[:, pad : pad + bw - n1])
        s2 = s.reshape(self.n_u, ng * width)
        tile = None
        if mean_src is not None:
            # The output's mean from S: the cover weights pulled back through the matrix.
            mean_dst = _dot64(self.pullback, s.reshape(-1, width))[:channels]
            with np.errstate(divide="ignore", invalid="ignore"):
                scale = np.asarray(mean_src, np.float64) / mean_dst
            ok = np.isfinite(scale) & (np.abs(scale - 1.0) < max_scale)
            if ok.any():
                full = np.ones(width)
                full[:channels] = np.where(ok, scale, 1.0)
                tile = np.tile(full.astype(np.float32), ng)
        P, H, W = self.dst_shape
        out = np.empty((P, H, W, channels), np.float32)
        ov = out.view(np.dtype((np.void, 4 * channels)))[..., 0]
        m = self.matrix
        row = 0
        # Block rows of F a chunk at a time: R for them (in the cache), then to the output.
        for face, b0, b1, i0, i1 in self.out_blocks:
            bw = i1 - i0
            step = max(1, _CHUNK_BYTES // (bw * ng * 4 * width))
            for j0 in range(b0, b1, step):
                j1 = min(j0 + step, b1)
                n = (j1 - j0) * bw
                res = _buffer(buffers, f"r{n}", (n, ng * width))
                lo, hi = int(m.indptr[row]), int(m.indptr[row + n])
                if _csr_matvecs is not None:
                    res.fill(0.0)
                    _csr_matvecs(
                        n,
                        self.n_u,
                        ng * width,
                        m.indptr[row : row + n + 1] - np.int32(lo),
                        m.indices[lo:hi],
                        m.data[lo:hi],
                        s2.ravel(),
                        res.ravel(),
                    )
                else:  # pragma: no cover
                    res[...] = m[row : row + n] @ s2
                row += n
                if tile is not None:
                    res *= tile
                vals = res.reshape(n, ng, width)
                if width != channels:
                    vals = np.ascontiguousarray(vals[..., :channels])
                vv = vals.view(np.dtype((np.void, 4 * channels))).reshape(n, ng)
                self._spread_rows(vv, ov, face, j0, j1, i0, i1, W, False)
        return out.reshape(-1, channels)

    def _spread(self, vals: np.ndarray, out: np.ndarray, collect: bool = False) -> None:
        """Write ``vals`` (n_F, 8) (any item type) to the images of F in ``out`` (P, H, W);
        with ``collect``, read them from there instead."""
        W = self.dst_shape[2]
        row = 0
        for face, b0, b1, i0, i1 in self.out_blocks:
            bw = i1 - i0
            step = max(1, _CHUNK_BYTES // (bw * vals[0].nbytes))
            for j0 in range(b0, b1, step):
                j1 = min(j0 + step, b1)
                n = (j1 - j0) * bw
                part = vals[row : row + n]
                row += n
                self._spread_rows(part, out, face, j0, j1, i0, i1, W, collect)

    def _spread_rows(
        self,
        part: np.ndarray,
        out: np.ndarray,
        face: int,
        j0: int,
        j1: int,
        i0: int,
        i1: int,
        W: int,
        collect: bool,
    ) -> None:
        """Rows j0..j1-1 of block (face, ..., i0, i1) of F: ``part`` (n, 8) to (or, with
        ``collect``, from) their images in ``out``."""
        for gi, act in enumerate(self.dst_action):
            v = part[:, gi].reshape(j1 - j0, i1 - i0)
            if self.dst_cube:
                there = face_view(out, act[face])[j0:j1, i0:i1]
            else:
                flip, q = act
                plane = out[0, ::-1] if flip else out[0]
                sh = q * (W // 4)
                there = plane[j0:j1, i0 + sh : i1 + sh]
            if collect:
                v[...] = there
            else:
                there[...] = v
