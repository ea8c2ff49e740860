"""Symmetric plans: a reduction inside building one :class:`~envshade.envmap.plan.Plan`.

The group of 16 maps g = M^f R^k X^m (R a quarter turn about +Y, M the mirror y -> -y, X the
mirror x -> -x) acts on the texels of some layouts as index permutations: on a lat-long map as
a row flip, a column reversal and a shift by W / 4 (W a multiple of 4); on a cube as a
permutation of the faces with a flip or transpose of each; on the mirror ball, sphere map,
angular and octahedral maps (centred on +Z) the two mirrors alone, as flips of the image. Each
element's action on a plane is affine in (row, column) (columns modulo W for lat-long), and is
derived from the layout's own maps at the plane's middle texel, then checked on sample texels
(:func:`actions`); padded positions (the seamless border) follow the same affine map.

A resampling between two layouts that admit the same elements, without rotation and with one
trilinear read per output texel, is equivariant: the taps of output texel g t are g applied to
the taps of t. So the taps are made only for representative output texels F (one texel per
orbit: per plane orbit, the texels smallest in row-major order among their images under the
plane's stabiliser), and :meth:`Images.apply` computes

1. S (n_box, k C) for each group of k elements and each block of F (with columns of its own,
   so that S and R stay in the CPU caches): the source's padded levels at the images of the
   positions its taps read (one gather of C-float texels), 2. R = M S, one CSR product with
   k C right-hand columns (several times faster per tap than with C columns), 3. R's k column
   groups written to the images of the block (one scatter); then the power match.

A lat-long source's u-levels then stop where the level's width is a multiple of 4, so the few
output texels nearest the poles average over a quarter of the circle of longitudes (within
0.5 % on the shared panoramas). With under 5 u-halvings left (or the v-levels less one), the
mirrors alone: texels with sin(theta) < 2^-cap would be filtered too little in u.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse._sparsetools import csr_matvecs  # (y += A X into a given y)

from ..threads import run_parts, split
from . import taps as tp
from .layouts import Layout, Shape, get_layout
from .mips import compact_solid_angles, halvings, power_scale, rip_runs, scale_rows, weighted_sum

__all__ = ["GROUP", "group_matrix", "actions", "symmetric_stencil", "Block", "Images"]

_BLOCK_ROWS = 16384  #: Representatives per block (about 100 bytes of scratch each).

#: An element (k, f, m): g = M^f R^k X^m.
GROUP: tuple[tuple[int, int, int], ...] = tuple(
    (k, f, m) for m in (0, 1) for f in (0, 1) for k in range(4)
)


def group_matrix(k: int, f: int, m: int) -> NDArray[np.float64]:
    """The 3x3 matrix of g = M^f R^k X^m (entries 0, +-1)."""
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k]
    turn = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], np.float64)
    return np.diag([1.0, -1.0 if f else 1.0, 1.0]) @ turn @ np.diag([-1.0 if m else 1.0, 1, 1])


_MATRICES = np.stack([group_matrix(*g) for g in GROUP])  # (16, 3, 3)


@dataclass(frozen=True)
class Action:
    """One element on a plane shape: texel (p, j, i) -> (plane[p], j', i') with
    j' = row[p] . (1, j, i) and i' = col[p] . (1, j, i), i' taken modulo ``wrap`` if set."""

    plane: NDArray[np.intp]  # (P,)
    row: NDArray[np.intp]  # (P, 3)
    col: NDArray[np.intp]  # (P, 3)
    wrap: int


def _chosen(layout: Layout, shape: Shape, elements: list[int]) -> list[Action]:
    """The actions of ``elements`` (all admitted) on ``shape``."""
    return [a for n in elements if (a := actions(layout, shape)[n]) is not None]


def _on_level(acts: list[Action], a: int, b: int) -> list[Action]:
    """Level 0's actions on level (a, b): in continuous coordinates their offsets
    K = c0 + (1 - cj - ci) / 2 halve with their axis (no element mixes unequal axes)."""
    m = np.array([(x.row, x.col) for x in acts])  # (E, 2, P, 3): all elements at once
    half, shift = (1 - m[..., 1:].sum(-1)) // 2, np.array([b, a])[:, None]
    assert not ((k := m[..., 0] + half) % (1 << shift)).any()
    m[..., 0] = (k >> shift) - half
    return [Action(x.plane, r, c, x.wrap >> a) for x, (r, c) in zip(acts, m, strict=True)]


def _images(acts: list[Action], q: int, j: NDArray, i: NDArray) -> tuple[NDArray, ...]:
    """The images of texels (j, i) (n,) of plane q under every action, each distinct row or
    column map made once (lat-long: 2 and 8 for 16 actions): the actions' planes (E,), the
    rows (R, n) and columns (Q, n) int32, and which row and column each action takes (E,)."""
    j, i = j.astype(np.int32), i.astype(np.int32)
    found: tuple[dict, dict] = ({}, {})  # (the distinct row and column maps)
    m = np.array([(a.row[q], a.col[q]) for a in acts]).tolist()  # (E, 2, 3)
    rsel, csel = (
        np.array([f.setdefault(tuple(x[r]), len(f)) for x in m]) for r, f in enumerate(found)
    )
    rows, cols = (np.array([sum((c[t] * v for t, v in ((1, j), (2, i)) if c[t]),
                                np.full(len(j), c[0], np.int32)) for c in f])
                  for f in found)  # fmt: skip
    if wrap := acts[0].wrap:  # (in [-wrap, 2 wrap): no integer division, no int64 temporaries)
        np.subtract(cols, wrap, out=cols, where=cols >= wrap)
        np.add(cols, wrap, out=cols, where=cols < 0)
    return np.array([a.plane[q] for a in acts], np.int32), rows, cols, rsel, csel


def _combine(images: tuple, row: int, plane: int, base: int, out: Sequence | NDArray) -> None:
    """out[e] (n,) = row j' + i' + plane p' + base for the image (p', j', i') under action e of
    :func:`_images` (flat indices; each row part made once)."""
    planes, rows, cols, rsel, csel = images
    parts: dict[tuple[int, int], NDArray] = {}
    for e, key in enumerate(zip(planes.tolist(), rsel.tolist(), strict=True)):
        if key not in parts:
            parts[key] = rows[key[1]] * row + (key[0] * plane + base)
        np.add(parts[key], cols[csel[e]], out=out[e])


@functools.lru_cache(maxsize=64)
def actions(layout: Layout, shape: Shape) -> tuple[Action | None, ...]:
    """Every element's texel permutation on ``shape`` (None where it is not one), in GROUP
    order: derived at each plane's middle texel (its image and the images of quarter-texel
    steps), then checked on 12 texels per plane (a source's levels follow level 0's:
    :meth:`Action.on_level`)."""
    P, H, W = shape
    jc, ic = H // 2, W // 2
    p = np.repeat(np.arange(P), 3)
    x = np.tile([ic + 0.5, ic + 0.75, ic + 0.5], P)
    y = np.tile([jc + 0.5, jc + 0.5, jc + 0.75], P)
    d = np.einsum("gab,nb->gna", _MATRICES, layout.texel_to_dir(p, x, y, shape)[0])
    p2, x2, y2 = (v.reshape(len(GROUP), P, 3) for v in layout.dir_to_texel(d, shape))
    # Every element at once: (G, P) planes and row and column maps, from the quarter steps.
    dx, dy = 4.0 * (x2[..., 1:] - x2[..., :1]), 4.0 * (y2[..., 1:] - y2[..., :1])
    steps = np.rint(np.stack([dy[..., 1], dy[..., 0], dx[..., 1], dx[..., 0]])).astype(np.intp)
    j0, i0 = np.floor(y2[..., 0]).astype(np.intp), np.floor(x2[..., 0]).astype(np.intp)
    row = np.stack([j0 - steps[0] * jc - steps[1] * ic, steps[0], steps[1]], -1)
    col = np.stack([i0 - steps[2] * jc - steps[3] * ic, steps[2], steps[3]], -1)
    wrap = W if layout.name == "latlong" else 0
    # The check: 12 texels per plane move as the matrices move their centres.
    jj, ii = np.random.default_rng(0).integers(0, (H, W), (P, 12, 2)).transpose(2, 0, 1)
    pp = np.repeat(np.arange(P), 12).reshape(P, 12)
    j2 = row[:, pp, 0] + row[:, pp, 1] * jj + row[:, pp, 2] * ii  # (G, P, 12)
    i2 = col[:, pp, 0] + col[:, pp, 1] * jj + col[:, pp, 2] * ii
    i2 = i2 % wrap if wrap else i2
    inside = ((j2 >= 0) & (j2 < H) & (i2 >= 0) & (i2 < W)).all(axis=(1, 2))
    ok = layout.valid(shape)[pp, jj, ii]
    q2, j2, i2 = p2[:, pp[ok], 0], np.clip(j2[:, ok], 0, H - 1), np.clip(i2[:, ok], 0, W - 1)
    image = layout.texel_to_dir(q2, i2 + 0.5, j2 + 0.5, shape)[0]  # (G, n, 3)
    centres = layout.texel_to_dir(pp[ok], ii[ok] + 0.5, jj[ok] + 0.5, shape)[0]
    moved = np.einsum("gab,nb->gna", _MATRICES, centres)
    close = (np.abs(image - moved) <= 1e-6 + 1e-5 * np.abs(moved)).all(axis=(1, 2))
    agree = inside & close & (p2 == p2[..., :1]).all(axis=(1, 2))
    return tuple(Action(p2[n, :, 0].astype(np.intp), row[n], col[n], wrap) if agree[n] else None
                 for n in range(len(GROUP)))  # fmt: skip


def _representatives(dst: Layout, shape: Shape, elements: list[int]) -> NDArray[np.intp]:
    """Flat indices of one output texel per orbit (see the module docstring), valid only."""
    P, H, W = shape
    acts = _chosen(dst, shape, elements)
    planes = np.array([[a.plane[p] for a in acts] for p in range(P)])
    out = []
    for p in range(P):
        if planes[p].min() != p:
            continue  # another plane of this orbit holds the representatives
        here = [a for a, q in zip(acts, planes[p], strict=True) if q == p]
        flips = [a for a in here if a.row[p][2] == 0 and a.col[p][1] == 0]  # (no transposes)
        rows, cols = ({tuple(getattr(a, n)[p]) for a in flips} for n in ("row", "col"))
        rep = np.arange(H * W)
        if len(rows) * len(cols) == len({(tuple(a.row[p]), tuple(a.col[p])) for a in flips}):
            # Every row map with every column map: the least texel of a flips' orbit has the
            # least row and the least column (1-D minima).
            wrap = here[0].wrap or 1 << 62
            j0 = np.min([r0 + rj * np.arange(H) for r0, rj, _ in rows], axis=0)
            i0 = np.min([(c0 + ci * np.arange(W)) % wrap for c0, _, ci in cols], axis=0)
            js, is_ = np.flatnonzero(j0 == np.arange(H)), np.flatnonzero(i0 == np.arange(W))
            rep = np.add.outer(js * W, is_).reshape(-1)
        if len(flips) < len(here):  # (transposes: of those, the least of all their images)
            least = np.empty(len(rep), np.int32)
            for t in np.array_split(np.arange(len(rep)), -(-len(rep) // tp.CHUNK)):
                flat = np.empty((len(here), len(t)), np.int32)
                _combine(_images(here, p, *np.divmod(rep[t], W)), W, 0, 0, flat)
                least[t] = flat.min(axis=0)
            rep = rep[least == rep]
        out.append(p * H * W + rep[dst.valid(shape)[p].reshape(-1)[rep]])
    return np.concatenate(out)


@dataclass(frozen=True)
class Block:
    """Representatives ``rows`` with columns of their own: raw (n_groups, n0, k) the map's own
    texel of the images of the n0 positions read on level 0 (read in place), -1 on its border,
    which border[g] = (rows, columns of stacked, store positions) fills; sources the store
    positions of the images of the others."""

    rows: slice
    raw: NDArray[np.int32]
    sources: NDArray[np.int32]
    border: tuple[tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int32]], ...]


@dataclass(frozen=True, eq=False)
class Images:
    """The stacked images of a symmetric plan by groups g of k = min(|G|, 4) elements and
    blocks of representatives, int32, each group's (n, k) part contiguous (take and put read
    strided indices slowly); targets[g] (n_F, k) output texels; weights (n_F,): each
    representative's solid angle over its stabiliser's order (the output's weighted sum is
    sum_g weights . values_g, its solid angles |G| sum(weights))."""

    blocks: tuple[Block, ...]
    targets: NDArray[np.int32]  # (n_groups, n_F, k)
    weights: NDArray[np.float32]

    @property
    def nbytes(self) -> int:
        arrays = [a for b in self.blocks for a in (b.raw, b.sources, *sum(b.border, ()))]
        return int(sum(a.nbytes for a in [self.targets, self.weights, *arrays]))

    def apply(self, matrix: sp.csr_matrix, level0: NDArray, store: NDArray, out: NDArray,
              scratch: Callable[..., NDArray], fresh: bool,
              source_mean: NDArray[np.float64] | None) -> None:  # fmt: skip
        """``out`` (n_dst, C) from level 0 (P, H, W, C) and the padded ``store`` (rows, C),
        through arrays from ``scratch(name, shape, dtype, fresh)``; with ``source_mean`` (C,)
        power-matched (:func:`~envshade.envmap.mips.power_scale`) afterwards. Texels move as
        single C-float items (numpy's take and put of whole rows)."""
        C, (n_groups, _, k) = store.shape[1], self.targets.shape
        item = np.dtype((np.void, 4 * C))
        stored, flat0 = store.reshape(-1).view(item), level0.reshape(-1).view(item)
        jobs = [(g, b) for g in range(n_groups) for b in self.blocks]
        sums = np.zeros((len(jobs), C))
        n_box = max(b.raw.shape[1] + b.sources.shape[1] for b in self.blocks)
        n_rows = max(b.rows.stop - b.rows.start for b in self.blocks)

        def compute(run: slice) -> None:  # (the jobs of a run, on one thread's scratch)
            stacked = scratch(f"stacked{run.start}", (n_box, k), item, fresh)
            values = scratch(f"values{run.start}", (n_rows, k * C), np.float32, fresh)
            for job, (g, block) in zip(range(len(jobs))[run], jobs[run], strict=True):
                r, n0 = block.rows, block.raw.shape[1]
                n = n0 + block.sources.shape[1]
                np.take(flat0, block.raw[g], out=stacked[:n0], mode="clip")
                rows, cols, positions = block.border[g]
                stacked[rows, cols] = stored[positions]  # (often none)
                np.take(stored, block.sources[g], out=stacked[n0:n], mode="clip")
                part = values[: r.stop - r.start]
                part[...] = 0.0
                csr_matvecs(len(part), n, k * C, matrix.indptr[r.start : r.stop + 1],
                            matrix.indices, matrix.data, stacked[:n].view(np.float32).reshape(-1),
                            part.reshape(-1))  # fmt: skip
                if source_mean is not None:
                    sums[job] = weighted_sum(self.weights[r], part).reshape(k, C).sum(axis=0)
                np.put(out.view(item), self.targets[g, r], part.view(item), "clip")

        run_parts(compute, split(len(jobs)))
        if source_mean is not None:
            total = n_groups * k * float(self.weights.sum(dtype=np.float64))
            if (factors := power_scale(source_mean, sums.sum(axis=0) / total)) is not None:
                scale_rows(out[:-1], factors)  # (the spare last row: see symmetric_stencil)


def _columns(read: NDArray[np.int32], indptr: NDArray[np.int32]) -> tuple[NDArray, list]:
    """Per block of at most _BLOCK_ROWS rows (taps ``read``, rows ``indptr``): its rows and the
    sorted positions they read; each tap's rank among them (sorted with the tap's number: no
    search, nor a table of every padded level, whose pages grow with the source)."""
    rank, blocks, n = np.empty(len(read), np.int32), [], len(indptr) - 1
    for rows in split(n, -(-n // _BLOCK_ROWS)):
        start, stop = int(indptr[rows.start]), int(indptr[rows.stop])
        keys = read[start:stop].astype(np.int64) << 32
        keys |= np.arange(stop - start)
        keys.sort()
        box = (keys >> 32).astype(np.int32)
        first = np.ones(len(box), bool)  # (the first of each run of equal positions)
        np.not_equal(box[1:], box[:-1], out=first[1:])
        rank[start + (keys & 0xFFFFFFFF)] = np.cumsum(first, dtype=np.int32) - 1
        blocks.append((rows, box[first]))
    return rank, blocks


def _plane_chunks(planes: NDArray) -> list[tuple[int, slice]]:
    """(plane, rows) pieces of at most tp.CHUNK rows sorted by plane (plane q: planes[q] on)."""
    return [(q, slice(c, min(c + tp.CHUNK, planes[q + 1]))) for q in range(len(planes) - 1)
            for c in range(planes[q], planes[q + 1], tp.CHUNK)]  # fmt: skip


def _source_images(grid: tp.SourceGrid, box: NDArray[np.int32], elements: list[int], k: int
                   ) -> tuple[NDArray, NDArray, tuple]:  # fmt: skip
    """The raw texels, sources and border fills of a :class:`Block` for sorted ``box``, by
    chunks of a plane of a level (one thread: two contend for the GIL over the small steps)."""
    level = np.searchsorted(grid.offset, box, side="right") - 1
    cuts = np.searchsorted(level, np.arange(len(grid.keys) + 1))
    n_groups, n0, spots = (
        len(elements) // k,
        int(cuts[1]),
        [divmod(e, k) for e in range(len(elements))],
    )
    raw = np.empty((n_groups, n0, k), np.int32)
    out = np.empty((n_groups, len(box) - n0, k), np.int32)
    level0, edges = _chosen(grid.layout, grid.shape, elements), []
    for lev in np.flatnonzero(np.diff(cuts)):
        (a, b), off = grid.keys[lev], int(grid.offset[lev])
        P, H, W = grid.shape[0], grid.shape[1] >> b, grid.shape[2] >> a
        p = (box[cuts[lev] : cuts[lev + 1]] - off) // ((H + 2) * (W + 2))
        acts = _on_level(level0, a, b)
        for q, rows in _plane_chunks(np.searchsorted(p, np.arange(P + 1)) + cuts[lev]):
            rest = (box[rows] - off) % ((H + 2) * (W + 2))
            j, i = (v - 1 for v in np.divmod(rest, W + 2))  # (padded: rows and columns from -1)
            images, plane = _images(acts, q, j, i), (H + 2) * (W + 2)
            if lev:
                there = slice(rows.start - n0, rows.stop - n0)
                _combine(images, W + 2, plane, off + W + 3, [out[g, there, c] for g, c in spots])
                continue
            views = [raw[g, rows, c] for g, c in spots]
            _combine(images, W, H * W, 0, views)
            planes, j2, i2, rsel, csel = images  # (images on level 0's border: its padding)
            bad = [[np.flatnonzero((v < 0) | (v >= n)) for v in x] for x, n in ((j2, H), (i2, W))]
            for e, (r, c) in enumerate(zip(rsel, csel, strict=True)):
                if len(cut := np.union1d(bad[0][r], bad[1][c])):
                    views[e][cut] = -1
                    padded = j2[r, cut] * (W + 2) + i2[c, cut] + (W + 3 + planes[e] * plane)
                    edges.append((np.full(len(cut), e), cut + rows.start, padded))
    el, n, at = (np.concatenate([x[m] for x in edges] or [np.zeros(0, np.intp)]) for m in range(3))
    fills = tuple((n[el // k == g], el[el // k == g] - g * k, at[el // k == g].astype(np.int32))
                  for g in range(n_groups))  # fmt: skip
    return raw, out, fills


def symmetric_stencil(key: tuple) -> tuple[sp.csr_matrix, dict, Images] | None:
    """The representatives' stencil matrix, the levels it reads and the images, for plan
    ``key`` by the reduction above; None where the reduction does not apply."""
    src_name, src_shape, dst_name, dst_shape, rotation, filter, antialias = key
    src, dst = get_layout(src_name), get_layout(dst_name)
    n_dst = int(np.prod(dst_shape))
    if rotation is not None or filter != "bilinear":
        return None
    if antialias and tp.supersampling(src, src_shape, dst, dst_shape, n_dst) > 1:
        return None
    mine, theirs = actions(src, src_shape), actions(dst, dst_shape)
    elements = [n for n in range(len(GROUP)) if mine[n] is not None and theirs[n] is not None]
    if len(elements) < 2:  # (the identity alone: no reduction)
        return None
    cap = None
    if src.name == "latlong" and any(GROUP[n][0] for n in elements):
        quarter = any(GROUP[n][0] % 2 for n in elements)  # (quarter turns: widths 4 n; half: 2 n)
        cap = halvings(src_shape[2]) - (2 if quarter else 1)
        if cap < max(halvings(src_shape[1]) - 1, 5):  # (too few u-levels left: mirrors alone)
            elements, cap = [n for n in elements if GROUP[n][0] == 0], None
    taps = tp.Taps(src, src_shape, cap)
    reps = _representatives(dst, dst_shape, elements)
    idx, w = tp.centre_taps(taps, dst, dst_shape, reps, None, filter, antialias)
    used = w != 0
    indptr = np.zeros(len(idx) + 1, np.int32)
    np.cumsum(used.sum(axis=1), out=indptr[1:])
    rank, columns = _columns(idx[used], indptr)
    acts = _chosen(dst, dst_shape, elements)
    P, H, W = dst_shape
    p, rest = np.divmod(reps, H * W)
    j, i = np.divmod(rest, W)
    planes = np.searchsorted(p, np.arange(P + 1))
    n_g, k = len(elements), min(len(elements), 4)
    targets = np.empty((n_g // k, len(reps), k), np.int32)
    stabiliser = np.ones(len(reps), np.float32)  # (the elements that fix each representative)
    parts = _plane_chunks(planes)

    def place(some: slice) -> None:
        for q, pl in parts[some]:
            flat = np.empty((n_g, pl.stop - pl.start), np.int32)
            _combine(_images(acts, q, j[pl], i[pl]), W, H * W, 0, flat)
            # A texel fixed by an element is its representative's image under several: the
            # last writes it, the others the spare row n_dst (threads: one writer each).
            fixed = np.flatnonzero((flat[1:] == flat[0]).any(axis=0))
            sub = flat[:, fixed]
            stabiliser[pl][fixed] += (sub[1:] == sub[0]).sum(axis=0)
            sub[np.stack([(sub[g + 1 :] == sub[g]).any(axis=0) for g in range(n_g)])] = n_dst
            flat[:, fixed] = sub
            targets[:, pl] = flat.reshape(n_g // k, k, -1).transpose(0, 2, 1)  # (group-major)

    run_parts(place, split(len(parts)))
    blocks = tuple(Block(r, *_source_images(taps.grid, box, elements, k)) for r, box in columns)
    width = max(len(box) for _, box in columns)
    matrix = sp.csr_matrix((w[used], rank, indptr), shape=(len(idx), width))
    omega = compact_solid_angles(dst, dst_shape)  # (broadcastable: index 0 along its 1s)
    at = tuple(v if n > 1 else 0 for v, n in zip((p, j, i), omega.shape, strict=True))
    weights = omega[at].astype(np.float32) / stabiliser
    flip = src.name == "latlong" and any(GROUP[n][1] for n in elements)  # (rows move under M)
    reads = {key: hit | hit[::-1] if flip else hit for key, hit in taps.reads().items()}
    return matrix, rip_runs(reads), Images(blocks, targets, weights)
