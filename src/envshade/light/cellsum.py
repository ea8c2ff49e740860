"""Lobe sums over every texel of a map, through a pyramid of power-centroid cells (a tree code).

The prefiltered value at a normal n is S(n) / Z, S(n) = sum_i K(n . d_i) L_i dOmega_i over every
texel i of the source (centres d_i, exact solid angles: the sum :func:`lobe_reference` makes)
and Z the lobe's integral. It is computed without sampling noise:

- The source texels are binned, by their centres, into the cells of a cube of g_0 cells per
  face edge (g_0 = m 2^L, 4 <= m < 8); each cell keeps its sums of L dOmega (per channel) and
  its power centroid (the mean of d_i weighted by luminance x dOmega). Coarser levels of
  g_0 / 2, g_0 / 4, ... m cells are exact sums of 2 x 2 children (a quadtree per face).
- A cell replaced by its centroid c contributes K(n . c) sum L dOmega: the first-order term of
  the Taylor expansion of K about c vanishes for luminance, and the error is the cell's second
  moment of power times K'' (second order in cell size over the distance to n, as in
  Barnes & Hut 1986 / Greengard's tree codes).
- The outputs are grouped in tiles (cube-grid cells of about ``tile`` radians). For a tile of
  centre t and radius rho, the tree is walked from the coarsest level: a cell whose centroid
  lies farther than rho + r / ``open_ratio`` from t (r the cell's largest extent) is summed
  whole, a nearer one is opened into its 4 children; at the finest level of that lobe (cells
  about ``1 / cells_per_width`` of the lobe width) every cell is summed. Cells on which the
  lobe is below 1e-14 of its peak for every output of the tile are skipped (the Gaussian-like
  Phong and Blinn lobes; GGX's power-law tail never is).

A constant map gives the constant up to the kernel's quadrature over the cells (the normaliser
is the same sum over a map of ones); the exact white furnace is restored by dividing by that
sum, made with the same cells.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..conventions import luminance
from ..envmap import LAYOUTS, EnvMap, cube_lookup
from ..threads import run_parts, thread_count
from .lobes import lobe_kernel

__all__ = ["CellPyramid", "kernel_sum", "lobe_sums"]

#: Largest dense (outputs x cells) block of one kernel product: 256 Ki float32 elements (1 MB,
#: so that the kernel's passes stay in the CPU caches: 2.5-3 x faster than 16 Mi blocks).
_PAIRS = 1 << 18
#: Lobe values below this fraction of the peak count as zero (Phong / Blinn far field).
_NEGLIGIBLE = 1e-14
#: Cells that an output's horizon crosses are opened down to this many levels above the
#: finest, where the lobe's slope at the horizon is above _KINK x its peak (GGX's mips 2 and up;
#: Phong and Blinn vanish smoothly there).
_HORIZON = 2
_KINK = 1e-6


@dataclass(frozen=True)
class _Level:
    """One level of the pyramid: g cells per face edge, flat cell id (face g + row) g + col;
    centroids (6 g^2, 3) float32 (unit), sums of [L dOmega, dOmega] (6 g^2, C + 1) float32 and
    the cells that hold texels (6 g^2,) bool."""

    g: int
    centroids: NDArray[np.float32]
    sums: NDArray[np.float32]
    alive: NDArray[np.bool_]

    @property
    def extent(self) -> float:
        """Largest angular distance from a cell's centroid to a point of the cell: its
        diagonal, at most 2 sqrt(2) / g (at the face centre)."""
        return 2.0 * np.sqrt(2.0) / self.g


class CellPyramid:
    """The texels of ``env`` binned into cube cells of ``finest`` (rounded up to m 2^L) cells
    per face edge and every coarser level down to m (see the module docstring)."""

    def __init__(self, env: EnvMap, finest: int) -> None:
        c = env.channels
        sa = env.solid_angles().reshape(-1)
        ok = np.flatnonzero(sa > 0) if env.geometry.masked else slice(None)
        d, sa = _texel_dirs(env)[ok], sa[ok]
        data = env.data.reshape(-1, c)[ok]
        g = _round_grid(finest)
        ids = _cell_ids(d, g)
        n = 6 * g * g
        power = [np.bincount(ids, data[:, ch] * sa, n) for ch in range(c)]
        lum = np.abs(luminance(data)) * sa
        wl = lum + 1e-9 * max(float(lum.sum() / sa.sum()), 1e-30) * sa
        vec = np.stack([np.bincount(ids, wl * d[:, a], n) for a in range(3)], axis=1)
        sums = np.stack(power + [np.bincount(ids, sa, n)], axis=1)
        self._env, self.channels = env, c
        # Each texel's luminance x dOmega, kept so that :meth:`without` removes what was added
        # (recomputed in another precision, the difference would outweigh the 1e-9 term).
        self._lum = np.zeros(env.solid_angles().size)
        self._lum[ok] = lum
        self._set_levels((g, vec, sums, np.bincount(ids, minlength=n)))

    def _set_levels(self, finest: tuple[int, NDArray, NDArray, NDArray]) -> None:
        """The levels from the finest one's (g, centroid sums, sums, counts), and every level's
        centroids (sum 6 g^2, 3) and sums (sum 6 g^2, C + 1) in one table, level li's cell c at
        row offsets[li] + c."""
        self._finest = finest
        self.levels = _build(*finest)
        self.centroids = np.concatenate([lv.centroids for lv in self.levels])
        self.sums = np.concatenate([lv.sums for lv in self.levels])
        self.offsets = np.cumsum([0] + [lv.centroids.shape[0] for lv in self.levels])

    def without(self, index: NDArray[np.intp]) -> CellPyramid:
        """The same pyramid with the power of the source texels ``index`` (flat, of positive
        solid angle) removed, as if they were black; their solid angle stays."""
        g, vec, sums, count = self._finest
        env = self._env
        d = _texel_dirs(env)[index]
        sa = env.solid_angles().reshape(-1)[index]
        power = env.data.reshape(-1, env.channels)[index].astype(np.float64) * sa[:, None]
        ids = _cell_ids(d, g)
        n = vec.shape[0]
        lum = self._lum[index]
        vec = vec - np.stack([np.bincount(ids, lum * d[:, a], n) for a in range(3)], axis=1)
        sums = sums.copy()
        for ch in range(env.channels):
            sums[:, ch] -= np.bincount(ids, power[:, ch], n)
        out = object.__new__(CellPyramid)
        out._env, out.channels, out._lum = env, self.channels, self._lum
        out._set_levels((g, vec, sums, count))
        return out

    def finest_for(self, cells: int) -> int:
        """Index of the coarsest level with at least ``cells`` cells per face edge (0 if none)."""
        for i in range(len(self.levels) - 1, -1, -1):
            if self.levels[i].g >= cells:
                return i
        return 0


def _texel_dirs(env: EnvMap) -> NDArray[np.float32]:
    """Texel centres of ``env``, flat (n, 3) float32 (cached by the layout)."""
    return env.geometry.texel_directions(env.plane_shape, np.float32).reshape(-1, 3)


def _cell_ids(d: NDArray[np.floating], g: int) -> NDArray[np.intp]:
    """Flat cell ids (face g + row) g + col of unit directions (n, 3) on a g-per-edge cube."""
    face, x, y = LAYOUTS["cube"].dir_to_texel(d, (6, g, g))
    row = np.minimum(y.astype(np.intp), g - 1)
    return (face * g + row) * g + np.minimum(x.astype(np.intp), g - 1)


def _build(g: int, vec: NDArray, sums: NDArray, count: NDArray) -> list[_Level]:
    """The levels from the finest (g per edge) down by 2 x 2 merges to an odd or < 8 edge."""
    levels = []
    while True:
        levels.append(_make_level(g, vec, sums, count))
        if g % 2 or g < 8:
            return levels
        g //= 2
        vec, sums, count = (_merge(x, g) for x in (vec, sums, count))


def _round_grid(cells: int) -> int:
    """m 2^L >= cells with 4 <= m < 8 (or cells itself below 8)."""
    cells = max(1, int(cells))
    if cells < 8:
        return cells
    shift = cells.bit_length() - 3
    return -(-cells >> shift) << shift if cells & ((1 << shift) - 1) else cells


def _merge(x: NDArray, g: int) -> NDArray:
    """Sum 2 x 2 children of a (6 (2g)^2, ...) level into (6 g^2, ...)."""
    tail = x.shape[1:]
    return x.reshape((6, g, 2, g, 2) + tail).sum(axis=(2, 4)).reshape((6 * g * g,) + tail)


def _make_level(g: int, vec: NDArray, sums: NDArray, count: NDArray) -> _Level:
    norm = np.linalg.norm(vec, axis=1, keepdims=True)
    cen = np.where(norm > 0, vec / np.maximum(norm, 1e-300), [[0.0, 0.0, 1.0]])
    return _Level(g, cen.astype(np.float32), sums.astype(np.float32), count > 0)


def lobe_sums(
    pyramid: CellPyramid,
    nrm: NDArray[np.float64],
    model: str,
    k: int,
    mips: int,
    width: float,
    cells_per_width: float = 3.0,
    open_ratio: float = 0.4,
    tile: float | None = None,
    points: tuple[NDArray[np.float32], NDArray[np.float32]] | None = None,
    threads: int | None = None,
) -> NDArray[np.float64]:
    """[sum K(n . d) L dOmega, sum K(n . d) dOmega] at normals (N, 3) -> (N, C + 1), float64.

    width: the lobe's angular scale (radians, :func:`~envshade.light.lobes.lobe_width`);
    the finest cells are about width / cells_per_width; a cell is summed whole where its
    extent is below ``open_ratio`` x its distance to the tile; tiles about ``tile`` radians
    (default 6 widths, within [0.1, pi / 2]). ``points``: directions (P, 3) and weights
    (P, C + 1) summed one by one besides the cells, by each tile within the lobe's reach.
    The tiles are shared among ``threads`` parts (default :func:`envshade.threads.thread_count`)
    run by :func:`envshade.threads.run_parts`; the result does not depend on their number.
    """
    finest = pyramid.finest_for(int(np.ceil(2.0 * cells_per_width / max(width, 1e-9))))
    size = tile if tile is not None else float(np.clip(6.0 * width, 0.1, np.pi / 2))
    order, cuts = _tiles(nrm, size)
    members = nrm[order]
    centres = np.add.reduceat(members, cuts[:-1], axis=0)
    centres /= np.maximum(np.linalg.norm(centres, axis=1, keepdims=True), 1e-300)
    of_tile = np.repeat(np.arange(len(cuts) - 1), np.diff(cuts))
    nearest = np.minimum.reduceat(np.einsum("ij,ij->i", members, centres[of_tile]), cuts[:-1])
    radii = np.arccos(np.clip(nearest, -1.0, 1.0))
    lobe = _Lobe(model, k, mips)
    reach = np.cos(np.minimum(radii + lobe.reach, np.pi)) - 1e-6
    out = np.empty((nrm.shape[0], pyramid.channels + 1))

    def sum_tiles(tiles: NDArray[np.intp]) -> None:
        # Each tile's cells and sums do not depend on the other tiles: any split gives the
        # same bits. The walk's (tile x cell) arrays shrink with the share of tiles.
        owner, cells = _walk(pyramid, finest, centres[tiles], radii[tiles], open_ratio, lobe)
        dirs, weights = pyramid.centroids[cells], pyramid.sums[cells]
        split = np.searchsorted(owner, np.arange(tiles.size + 1))
        for i, t in enumerate(tiles):
            idx = order[cuts[t] : cuts[t + 1]]
            d_t, w_t = dirs[split[i] : split[i + 1]], weights[split[i] : split[i + 1]]
            if points is not None:
                near = points[0] @ centres[t].astype(np.float32) >= reach[t]
                d_t = np.concatenate([d_t, points[0][near]])
                w_t = np.concatenate([w_t, points[1][near]])
            out[idx] = kernel_sum(nrm[idx], d_t, w_t, model, k, mips)

    # Every threads-th tile to each thread (neighbours, of similar cost, go to different
    # threads); NumPy and BLAS release the GIL in the walk's and the kernel's large arrays.
    count = max(1, min(thread_count() if threads is None else threads, len(cuts) - 1))
    run_parts(sum_tiles, [np.arange(i, len(cuts) - 1, count) for i in range(count)])
    return out


class _Lobe:
    """What the walk needs of a lobe: ``reach``, the largest angle from its axis where it is
    at least _NEGLIGIBLE x its peak (bisection; pi / 2 for GGX, which is 0 below the horizon),
    and ``kinked``, whether its slope at the horizon is above _KINK x its peak."""

    def __init__(self, model: str, k: int, mips: int) -> None:
        def kernel(angle: float) -> float:
            return float(lobe_kernel(model, k, mips, np.full(1, np.cos(angle)))[0])

        peak = kernel(0.0)
        lo, hi = 0.0, np.pi
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if kernel(mid) >= _NEGLIGIBLE * peak else (lo, mid)
        self.reach = hi
        self.kinked = kernel(np.arccos(0.01)) / (0.01 * peak) > _KINK


def _walk(
    pyramid: CellPyramid,
    finest: int,
    centres: NDArray[np.float64],
    radii: NDArray[np.float64],
    open_ratio: float,
    lobe: _Lobe,
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The cells summed for every tile (centres (T, 3), radii (T,)), all tiles at once: the
    tile of each (M,), sorted, and its row in ``pyramid.centroids`` / ``sums`` (M,).

    Every test compares the cosine between a cell's centroid and the tile's centre with a
    threshold of that tile and level: with theta their angle, rho the tile's radius and e the
    cell's extent, a cell is skipped where theta > rho + e + reach, summed whole where
    theta >= rho + e / open_ratio and (for a kinked lobe, on levels _HORIZON above the
    finest) |theta - pi / 2| >= rho + e, and opened otherwise (summed at the finest level).
    """
    levels = pyramid.levels
    top = len(levels) - 1
    count = levels[top].centroids.shape[0]
    tile = np.repeat(np.arange(centres.shape[0]), count)
    cell = np.tile(np.arange(count), centres.shape[0])
    c32 = centres.astype(np.float32)
    owners, rows = [], []
    for li in range(top, finest - 1, -1):
        lv = levels[li]
        keep = lv.alive[cell]
        tile, cell = tile[keep], cell[keep]
        cos = np.einsum("ij,ij->i", lv.centroids[cell], c32[tile])
        near = np.cos(np.minimum(radii + lv.extent + lobe.reach, np.pi)) - 1e-6
        keep = cos >= near.astype(np.float32)[tile]
        tile, cell, cos = tile[keep], cell[keep], cos[keep]
        if li > finest:  # far from the lobe's peak and from every output's horizon
            far = np.cos(np.minimum(radii + lv.extent / open_ratio, np.pi))
            whole = cos <= far.astype(np.float32)[tile]
            if li >= finest + _HORIZON and lobe.kinked:
                off = np.sin(np.minimum(radii + lv.extent, np.pi / 2))
                whole &= np.abs(cos) >= off.astype(np.float32)[tile]
        else:
            whole = np.ones(cell.shape, bool)
        owners.append(tile[whole])
        rows.append(cell[whole] + pyramid.offsets[li])
        opened = ~whole
        if li == finest or not opened.any():
            break
        tile, cell = np.repeat(tile[opened], 4), _children(cell[opened], lv.g)
    owner = np.concatenate(owners)
    order = np.argsort(owner, kind="stable")
    return owner[order], np.concatenate(rows)[order]


def _children(cells: NDArray[np.intp], g: int) -> NDArray[np.intp]:
    """The 4 children (at 2 g cells per face edge) of each cell, (4 n,) in cell order."""
    face, rest = np.divmod(cells, g * g)
    row, col = np.divmod(rest, g)
    g2 = 2 * g
    base = (face * g2 + 2 * row) * g2 + 2 * col
    return (base[:, None] + np.array([0, 1, g2, g2 + 1])[None, :]).reshape(-1)


def _tiles(nrm: NDArray[np.float64], size: float) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """The normals grouped by the cells of a cube about ``size`` wide: their order (N,) and
    where each group starts in it, with N last (T + 1,)."""
    g = max(1, int(np.ceil((np.pi / 2) / max(size, 1e-9))))
    face, s, t = cube_lookup(nrm)
    ids = (face * g + np.minimum((t * g).astype(np.intp), g - 1)) * g + np.minimum(
        (s * g).astype(np.intp), g - 1
    )
    order = np.argsort(ids, kind="stable")
    cuts = np.flatnonzero(np.diff(ids[order])) + 1
    return order, np.concatenate([[0], cuts, [ids.size]])


def kernel_sum(
    nrm: NDArray[np.float64],
    dirs: NDArray[np.float32],
    weights: NDArray[np.float32],
    model: str,
    k: int,
    mips: int,
) -> NDArray[np.float64]:
    """sum_j K(n_i . d_j) w_j: normals (N, 3), directions (M, 3), weights (M, W) -> (N, W)."""
    out = np.zeros((nrm.shape[0], weights.shape[1]))
    if dirs.shape[0] == 0:
        return out
    d32 = np.ascontiguousarray(dirs.T)
    n32 = nrm.astype(np.float32)
    step = max(1, _PAIRS // dirs.shape[0])
    for a in range(0, nrm.shape[0], step):
        out[a : a + step] = lobe_kernel(model, k, mips, n32[a : a + step] @ d32) @ weights
    return out
