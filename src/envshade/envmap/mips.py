"""The one mip (rip) chain of every layout: seamless, solid-angle-weighted box filtering.

Level (a, b) has its columns halved a times and its rows b times. Each halving replaces two
texels by their solid-angle-weighted mean, sum(omega L) / sum(omega), and the merged texel's
solid angle is the sum, so every level keeps the power sum(omega L) of level 0 (exactly for
lat-long and cube maps, whose children partition the parent; disc layouts' texels outside the
disc have omega = 0 and never contribute). Cube and probe maps have square levels (a, a); a
lat-long map also has the rip levels a > b (narrower in u than in v), which a resampler reads
near the poles, where lat-long texels are narrow in u by sin(theta): they are built only over
the rows a plan reads (:func:`rip_runs`). All arithmetic is float32, in blocks of rows (no
full-size temporaries, no float64 copy of the source).

A padded level (P, H + 2, W + 2, C) carries the layout's seamless border from its pad table
(:meth:`envshade.envmap.layouts.Layout.pad_table`): the adjacent cube face, the mean of the three
texels at a cube corner, the wrapped lat-long column and the pole value (the mean of the first or
last row), the mirrored octahedral border; zero where there is no data.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.sparse._sparsetools import csr_matvecs  # (y += A X into a given y)

from ..threads import run_parts, split
from .layouts import Layout, Shape

__all__ = ["Levels", "mip_chain", "halvings", "rip_runs", "weighted_mean", "weighted_sum",
           "power_scale", "scale_rows"]  # fmt: skip

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
#: Floats of a level handled at a time while halving (the temporaries stay in the CPU caches).
_BLOCK_FLOATS = 1 << 18
#: Rows of a map summed at a time in float32 for its mean radiance (then added in float64).
_MEAN_ROWS = 32


def halvings(n: int) -> int:
    """How often n can be halved exactly (0 for odd n)."""
    k = 0
    while n % 2 == 0 and n >= 2:
        n //= 2
        k += 1
    return k


def compact_solid_angles(layout: Layout, shape: Shape) -> F64:
    """Texel solid angles in a broadcastable shape: (1, H, 1) for lat-long (rows share them),
    (1, N, N) for the cube (faces share them), (P, H, W) otherwise."""
    w = layout.solid_angles(shape)
    return w[:, :, :1] if layout.name == "latlong" else w[:1] if layout.name == "cube" else w


def rip_runs(reads: dict[tuple[int, int], NDArray[np.bool_]]) -> dict[tuple[int, int], list]:
    """The rows (runs, as slices) to build of each level read, from its padded rows read (H' +
    2,): all rows but of a lat-long's rip levels (a > b), there those of the level and of the rip
    levels made from it, (a + 1, b) on (the pole beyond the first or last row: that row's mean)."""
    runs = {key: [slice(0, len(hit) - 2)] for key, hit in reads.items()}
    for b in {b for a, b in reads if a > b}:
        top = max(a for a, c in reads if c == b)
        rows = np.zeros(len(reads[(top, b)]) - 2, bool)
        for a in range(top, b, -1):
            if (hit := reads.get((a, b))) is not None:
                rows |= hit[1:-1]  # (a tap reads two rows: with a pole, the first or last)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], rows.view(np.int8), [0]])))
            runs[(a, b)] = [slice(int(s), int(e)) for s, e in edges.reshape(-1, 2)]
    return runs


@functools.lru_cache(maxsize=16)
def _pairs(channels: int, weight: float) -> F32:
    """(2C, C): ``weight`` times the sum of two texels of C channels side by side in a row
    (a matrix product runs one long loop per row, not numpy's C-float inner loops)."""
    m = np.tile(np.eye(channels, dtype=np.float32) * np.float32(weight), (2, 1))
    m.setflags(write=False)
    return m


def _halving(a: int, b: int) -> tuple[tuple[int, int], bool, bool]:
    """The level (a, b) is made from; are rows, columns halved (a < b: odd widths, capped u)?"""
    if a == b:  # (2 x 2 boxes)
        return (a - 1, b - 1), True, True
    return ((a, b - 1), True, False) if a < b else ((a - 1, b), False, True)


@functools.lru_cache(maxsize=16)
def _weights(layout: Layout, shape: Shape, key: tuple[int, int], C: int) -> tuple[F64, F32 | None]:
    """Level ``key``'s broadcastable solid angles; each texel's share of its merged texel on the
    level it is made from, float32 per channel (None: halves). Cached: geometry alone."""
    (a, b), rows, cols = _halving(*key)
    w = _weights(layout, shape, (a, b), C)[0] if a or b else compact_solid_angles(layout, shape)
    ws = w[:, 0::2] + w[:, 1::2] if rows and w.shape[1] > 1 else w
    if cols:
        ws = ws[:, :, 0::2] + ws[:, :, 1::2] if w.shape[2] > 1 else 2.0 * ws
    share: F32 | None = None
    if rows or w.shape[2] > 1:  # children's solid angles over their parent's, per channel
        kr, kc = (2 if rows and w.shape[1] > 1 else 1), (2 if cols and w.shape[2] > 1 else 1)
        kids, parent = w.reshape(w.shape[0], w.shape[1] // kr, kr, -1, kc), ws[:, :, None, :, None]
        share = np.divide(kids, parent, out=np.zeros(kids.shape), where=parent > 0).reshape(w.shape)
        share = np.repeat(share.astype(np.float32)[..., None], C if w.shape[2] > 1 else 1, axis=3)
    return ws, share


def _halve(data: F32, share: F32 | None, rows: bool, cols: bool, out: F32, runs: list) -> None:
    """Solid-angle-weighted means of pairs of rows and/or columns of ``data`` (P, H, W, C)
    (``share``: :func:`_weights`) into ``out`` (only the output rows in ``runs``)."""
    P, H, W, C = data.shape
    pairs = _pairs(C, 1.0 if share is not None else 0.5)
    step = max(1, _BLOCK_FLOATS // (W * C * P * (2 if rows else 1)))
    blocks = [(r0, min(r0 + step, run.stop)) for run in runs
              for r0 in range(run.start, run.stop, step)]  # fmt: skip

    def halve_blocks(some: slice) -> None:
        for r0, r1 in blocks[some]:
            src = slice(2 * r0, 2 * r1) if rows else slice(r0, r1)
            part = data[:, src]
            if share is not None:
                part = part * (share[:, src] if share.shape[1] > 1 else share)
            if rows:
                part = part[:, 0::2] + part[:, 1::2]
            if cols:
                np.matmul(part.reshape(P, r1 - r0, W // 2, 2 * C), pairs, out=out[:, r0:r1])
            else:
                out[:, r0:r1] = part

    run_parts(halve_blocks, split(len(blocks)) if len(blocks) >= 4 else [slice(None)])


def weighted_mean(texels: F32, w: F64) -> F64:
    """sum(omega L) / sum(omega), (C,) float64, of texels (P, H, W, C) with broadcastable solid
    angles ``w``: blocks of _MEAN_ROWS rows summed in float32, added in float64."""
    P, H, W, C = texels.shape
    wf, total = w.astype(np.float32), np.zeros(C)
    for r0 in range(0, H, _MEAN_ROWS):
        rows = slice(r0, r0 + _MEAN_ROWS)
        block = texels[:, rows]  # (planes that share solid angles summed first)
        block = block.sum(axis=0, keepdims=True) if wf.shape[0] == 1 < P else block
        shared = wf.shape[2] == 1  # (rows share solid angles: rows of W C values weighted)
        weights = np.broadcast_to(wf[:, rows], block.shape[:2] + (1 if shared else W,))
        part = weighted_sum(weights.reshape(-1), block.reshape(-1, W * C if shared else C))
        total += part.reshape(-1, C).sum(axis=0, dtype=np.float64)
    return total / (float(w.sum()) * (P * H * W // w.size))  # (each w broadcast alike)


def weighted_sum(weights: F32, values: F32) -> F32:
    """weights . values, (n,) . (n, m) -> (m,) float32, as a one-row sparse product: not BLAS,
    whose threads spin after a call and take the cores of the caller's own threads."""
    n, m = values.shape
    out, flat = np.zeros(m, np.float32), np.ascontiguousarray(values, np.float32).reshape(-1)
    csr_matvecs(1, n, m, np.array([0, n], np.int32), np.arange(n, dtype=np.int32),
                np.ascontiguousarray(weights, np.float32), flat, out)  # fmt: skip
    return out


def power_scale(source_mean: F64, mean: F64) -> F32 | None:
    """Factors (C,) float32 that give a resampled map of mean radiance ``mean`` its source's;
    1 beyond a 10 % correction (signed or near-zero data); None where none is made."""
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = source_mean / mean
    ok = np.isfinite(scale) & (np.abs(scale - 1.0) < 0.1)
    return np.where(ok, scale, 1.0).astype(np.float32) if ok.any() else None


def scale_rows(values: F32, factors: F32) -> None:
    """``values`` (n, m) *= ``factors`` (m,), as rows of 256 texels ((n, 3) * (3,) is slow, and
    rows of 1024 RGB texels, 12 KiB, ran 4-9x slower in some processes than rows of 3 KiB)."""
    rows = values.reshape(-1, math.gcd(len(values), 256) * values.shape[1])
    rows *= np.tile(factors, rows.shape[1] // values.shape[1])


class Levels:
    """The mip (lat-long: rip) levels of one map, built on demand.

    layout, shape : the map's geometry, shape (P, H, W); data : (P, H, W, C) float32 (a view of
    the map's texels: level 0 is never copied, except masked to zero outside a disc).
    slots : where level (a, b) is built, a padded (P, H' + 2, W' + 2, C) array (default new
    arrays); ``copy0``: level 0 is copied into its slot too (else only its border is filled).
    runs : the rows to build of some levels (:func:`rip_runs`); default every row.
    """

    def __init__(self, layout: Layout, shape: Shape, data: F32,
                 slots: Callable[[tuple[int, int]], F32] | None = None, copy0: bool = True,
                 runs: dict[tuple[int, int], list] | None = None) -> None:  # fmt: skip
        self.layout, self.shape, self.slots, self.copy0 = layout, shape, slots, copy0
        self.latlong = layout.name == "latlong"
        data = np.asarray(data, np.float32)
        if layout.masked:
            data = np.where(layout.valid(shape)[..., None], data, np.float32(0.0))
        if slots is not None and copy0:  # level 0 copied into its padded slot
            np.copyto(inner := slots((0, 0))[:, 1:-1, 1:-1], data)
            data = inner
        w0 = compact_solid_angles(layout, shape)
        self._levels: dict[tuple[int, int], tuple[F32, F64]] = {(0, 0): (data, w0)}
        self._runs = runs or {}  # (the rows built; default all. Stale rows are never read)

    def mean(self) -> NDArray[np.float64]:
        """The solid-angle-weighted mean radiance (C,), from the coarsest square level built so
        far (every level keeps the power; no level is built for it)."""
        top = max(a for a, b in self._levels if a == b)
        return weighted_mean(*self._levels[(top, top)])

    def level(self, a: int, b: int) -> tuple[F32, F64]:
        """Level (a, b): texels (P, H', W', C) float32 and broadcastable solid angles."""
        key = (a, b)
        if key not in self._levels:
            parent, rows, cols = _halving(a, b)
            data = self.level(*parent)[0]
            P, H, W, C = data.shape
            shape = (P, H // 2 if rows else H, W // 2 if cols else W, C)
            if self.slots is not None:  # (rows outside the runs keep stale values: never read)
                out = self.slots(key)[:, 1:-1, 1:-1]
            else:
                out = (np.zeros if key in self._runs else np.empty)(shape, np.float32)
            ws, share = _weights(self.layout, self.shape, key, C)
            _halve(data, share, rows, cols, out, self._runs.get(key, [slice(0, shape[1])]))
            self._levels[key] = (out, ws)
        return self._levels[key]

    def padded(self, a: int, b: int) -> F32:
        """Level (a, b) with its seamless border, (P, H' + 2, W' + 2, C): its slot, or a new
        array."""
        data, _ = self.level(a, b)
        P, H, W, C = data.shape
        if self.slots is not None:  # (level 0 without copy0: only its border is filled)
            out = self.slots((a, b))
        else:
            out = np.empty((P, H + 2, W + 2, C), np.float32)
            out[:, 1:-1, 1:-1] = data
        if self.latlong:
            poles = data[:, [0, -1]].mean(axis=2, dtype=np.float64)  # (P, 2, C)
            out[:, [0, -1]] = poles[:, :, None].astype(np.float32)
            for run in self._runs.get((a, b), [slice(0, H)]):  # (only the rows built: pages)
                out[:, run.start + 1 : run.stop + 1, [0, -1]] = data[:, run][:, :, [-1, 0]]
            return out
        where, texels, inside = _ring(self.layout, (P, H, W))
        out[where] = np.where(inside[:, None], data[texels], np.float32(0))
        if self.layout.name == "cube":  # GL_TEXTURE_CUBE_MAP_SEAMLESS corners
            for j, dj in ((0, 1), (H + 1, -1)):
                for i, di in ((0, 1), (W + 1, -1)):
                    corner = data[:, j + dj - 1, i + di - 1]  # (the texel inside the corner)
                    three = out[:, j + dj, i] + out[:, j, i + di] + corner
                    out[:, j, i] = three / np.float32(3.0)
        return out


@functools.lru_cache(maxsize=64)
def _ring(layout: Layout, shape: Shape) -> tuple[tuple, tuple, NDArray[np.bool_]]:
    """The border of a padded level: its positions (plane, row, column), the texel each reads
    (plane, row, column) and whether there is one (not where there is no data, nor at a cube
    corner, which is filled apart)."""
    table = layout.pad_table(shape)
    border = np.ones(table.shape, bool)
    border[:, 1:-1, 1:-1] = False
    where = np.nonzero(border)
    texels = table[where]
    return where, np.unravel_index(np.maximum(texels, 0), shape), texels >= 0


def mip_chain(layout: Layout, shape: Shape, data: F32, min_size: int = 1) -> list[F32]:
    """Square mip levels (P, H', W', C) float32 of ``data`` (P, H, W, C), level 0 first:
    solid-angle-weighted 2 x 2 boxes, power-exact. Stops when a side is odd or would drop
    below ``min_size``."""
    levels = Levels(layout, shape, data)
    out = [levels.level(0, 0)[0]]
    H, W = shape[1], shape[2]
    while H % 2 == 0 and W % 2 == 0 and min(H, W) // 2 >= max(1, min_size):
        out.append(levels.level(len(out), len(out))[0])
        H, W = H // 2, W // 2
    return out
