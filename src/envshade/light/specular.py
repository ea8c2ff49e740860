"""Prefiltered specular environment maps and the split-sum BRDF lookup table.

``prefilter_specular`` builds a mip chain: mip k (face edge max(1, size >> k); a lat-long of
2 edge x 4 edge) holds the environment convolved with the lobe of :mod:`envshade.light.lobes`
(GGX of roughness k / (mips - 1), or cmft's Phong / Blinn exponents), evaluated at the texel
centres of the layout asked for (a lat-long is not resampled from a cube). GGX mip 0
(roughness 0, a mirror) is the source texel that contains each texel centre.

Method: the source is split in two.

- Bright texels of the source (luminance above 8 x the median and among the 16384 largest
  luminance x solid angle products: the sun, lamps) are summed exactly for every output texel,
  sum K(n.l) L dOmega / Z with Z the lobe's integral (:func:`~envshade.light.lobes.lobe_norm`).
  For mip k they are first merged into the cells of a cube of about 2 pi / width cells per
  face edge (width: :func:`~envshade.light.lobes.lobe_width`), each cell placed at its power
  centroid, so the quadrature error of a cell is second order in (cell / lobe width); cells
  farther than 0.25 rad (or 12 widths) from a tile of output texels are merged 4 x coarser.
- The rest, of modest dynamic range, resampled once (``EnvMap.to_cube``) to a working cube
  of 2 x ``size`` per face (no finer than the source's own detail), is filtered by importance
  sampling (Krivanek & Colbert 2008, GPU Gems 3 ch. 20): the same Hammersley samples of the
  lobe for every texel (two shifted patterns, more where they disagree); sample
  j, of pdf p_j, reads bilinearly the level of the solid-angle-weighted mip chain
  (``EnvMap.mips``) nearest to 0.5 log2(Omega_s / Omega_p), Omega_s = 1 / (S p_j),
  Omega_p = 4 pi / (6 W^2); estimates are normalised by their weights.

A constant environment is returned exactly (white furnace: nothing is bright, and the sampled
estimate is normalised). Bilinear taps across a face edge read the neighbouring face through
the cube layout's pad table (``envmap.layouts``), so mips are continuous across edges.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..checks import as_choice
from ..conventions import latlong_uv_to_dir, luminance
from ..envmap import (
    CubeMap,
    EnvMap,
    LatLongMap,
    cube_lookup,
    cube_texel_directions,
    latlong_texel_directions,
)
from . import _budget
from ._blas import single_blas
from .lobes import (
    MODELS,
    ggx_reference,
    hammersley,
    lobe_alpha,
    lobe_kernel,
    lobe_norm,
    lobe_reference,
    lobe_samples,
    lobe_width,
    phong_exponent,
)

__all__ = [
    "MODELS",
    "LAYOUTS",
    "prefilter_specular",
    "brdf_lut",
    "ggx_reference",
    "lobe_reference",
    "hammersley",
    "mip_sizes",
    "cube_to_latlong",
    "phong_exponent",
]

LAYOUTS = ("cube", "latlong")

Progress = Callable[[int, int], None]

#: Bright texels: luminance above this multiple of the median ...
_BRIGHT_REL = 8.0
#: ... and at most this many (the largest luminance x solid angle products).
_BRIGHT_MAX = 16384
#: (outputs x bright cells) elements per block of the exact sum (16 MiB of float32).
_PAIRS = 1 << 22
#: Added to every sample's level of detail.
_LOD_BIAS = -0.5
#: Coarsest level read: at least this many texels per face edge.
_MIN_FACE = 8
#: Normals x bright cells up to which the exact sum is one dense product.
_DENSE = 1 << 24
#: Bright cells per lobe width (times pi / 2 at a face centre)
_CELLS = 2.0
#: Distance (radians) beyond which bright cells are merged coarser (see _exact).
_FAR = 0.25
#: Relative gap between two sampled estimates above which a texel is refined ...
_REFINE_TOL = 0.005
#: ... (at most this share of the texels, the largest gaps first) ...
_REFINE_SHARE = 0.08
#: ... with this many more shifted sample patterns.
_REFINE = 14
#: Lookups per vectorised batch of the sampled part (bounds its temporaries).
_ELEMENTS = 1 << 20


def mip_sizes(size: int, mips: int) -> list[int]:
    """Face edges of the chain: max(1, size >> k) for k < mips."""
    return [max(1, int(size) >> k) for k in range(int(mips))]


def _default_samples(k: int) -> int:
    """Samples per estimate for mip k (two estimates are made): 32 at mips 0 and 1, 64 at
    mips 2 and 3, 128 at 4 and 5, 256 beyond (the wide lobes of the small mips reach far,
    and cost little)."""
    return 32 if k < 2 else 64 if k < 4 else 128 if k < 6 else 256


class _Chain:
    """The working cube's mip chain (``EnvMap.mips``) with a one-texel border per face read
    through the cube layout's pad table, all levels in one flat array per channel, so that a
    lookup can read a different level for every element."""

    def __init__(self, cube: CubeMap) -> None:
        levels = cube.mips()
        self.c = cube.channels
        self.sizes = np.array([lv.size for lv in levels], dtype=np.intp)
        self.top = max(0, int(np.count_nonzero(self.sizes >= _MIN_FACE)) - 1)
        padded = []
        for lv in levels:
            shape = lv.plane_shape
            table = lv.geometry.pad_table(shape)
            table = np.where(table >= 0, table, lv.geometry.nearest_valid(shape))
            padded.append(lv.data.reshape(-1, lv.channels)[table.reshape(-1)])
        self.offsets = np.concatenate([[0], np.cumsum([p.shape[0] for p in padded])[:-1]])
        flat = np.concatenate(padded, axis=0)
        self.planes = [np.ascontiguousarray(flat[:, ch]) for ch in range(self.c)]

    def sample(self, d: NDArray[np.float32], lod: NDArray) -> list[NDArray[np.float32]]:
        """Bilinear lookup of directions (k, 3) at levels of detail (k,): one (k,) per channel.

        The nearest level (no blend between two): the level of a sample depends only on its
        pdf, the same for every texel, so this adds no spatial seams.
        """
        face, s, t = cube_lookup(d)
        level = np.clip(np.rint(lod), 0, self.top).astype(np.intp)
        n = self.sizes[level]
        p = n + 2
        x = s * n + 0.5
        y = t * n + 0.5
        x0 = np.clip(np.floor(x).astype(np.intp), 0, p - 2)
        y0 = np.clip(np.floor(y).astype(np.intp), 0, p - 2)
        fx = (x - x0).astype(np.float32)
        fy = (y - y0).astype(np.float32)
        i00 = self.offsets[level] + (face * p + y0) * p + x0
        out = []
        for plane in self.planes:
            v00, v01 = np.take(plane, i00), np.take(plane, i00 + 1)
            v10, v11 = np.take(plane, i00 + p), np.take(plane, i00 + p + 1)
            top = v00 + fx * (v01 - v00)
            bot = v10 + fx * (v11 - v10)
            out.append(top + fy * (bot - top))
        return out


class _Bright:
    """The bright texels of the source: flat indices (K,), directions (K, 3), L dOmega (K, C),
    taken from the source itself (the texels, centres and solid angles the brute force sums)."""

    def __init__(self, env: EnvMap) -> None:
        flat = env.data.reshape(-1, env.channels)
        sa = env.solid_angles().reshape(-1)
        lum = luminance(flat)
        valid = sa > 0
        median = float(np.median(lum[valid])) if valid.any() else 0.0
        cand = np.flatnonzero((lum > _BRIGHT_REL * max(median, 0.0)) & valid)
        if cand.size > _BRIGHT_MAX:
            power = np.abs(lum[cand]) * sa[cand]
            cand = cand[np.argpartition(power, -_BRIGHT_MAX)[-_BRIGHT_MAX:]]
        self.index = cand
        if isinstance(env, LatLongMap):
            j, i = np.divmod(cand, env.width)
            self.dirs = latlong_uv_to_dir((i + 0.5) / env.width, (j + 0.5) / env.height)
        else:
            self.dirs = env.directions().reshape(-1, 3)[cand]
        self.weights = flat[cand].astype(np.float64) * sa[cand, None]

    def __len__(self) -> int:
        return int(self.index.size)

    def cells(self, g: int) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
        """The texels merged into the cells of a g x g-per-face cube: sorted cell ids
        (face g + row) g + column (M,), power centroids (M, 3), sums of L dOmega (M, C)."""
        face, s, t = cube_lookup(self.dirs)
        j = np.minimum((t * g).astype(np.intp), g - 1)
        i = np.minimum((s * g).astype(np.intp), g - 1)
        uniq, inv = np.unique((face * g + j) * g + i, return_inverse=True)
        m = uniq.size
        wl = np.abs(luminance(self.weights)) + 1e-300
        cen = np.stack([np.bincount(inv, wl * self.dirs[:, a], m) for a in range(3)], axis=1)
        cen = cen / np.linalg.norm(cen, axis=1, keepdims=True)
        c = self.weights.shape[1]
        sums = np.stack([np.bincount(inv, self.weights[:, ch], m) for ch in range(c)], axis=1)
        return uniq, cen.astype(np.float64), sums.astype(np.float64)


def _work_size(env: EnvMap, size: int) -> int:
    """Face edge of the working cube: 2 size, but no finer than the source's own detail."""
    native = env.size if isinstance(env, CubeMap) else max(1, env.height // 2)
    w = int(size)
    while w < 2 * size and 2 * w <= max(native, size):
        w *= 2
    return w


def prefilter_specular(
    env: EnvMap,
    size: int = 256,
    mips: int = 9,
    model: str = "ggx",
    samples: int | None = None,
    progress: Progress | None = None,
    layout: str = "cube",
) -> list[EnvMap]:
    """Prefiltered specular mip chain of ``env``: ``mips`` maps, face edges size >> k.

    layout : ``cube`` (CubeMaps, (6, n, n, C)) or ``latlong`` (LatLongMaps, (2 n, 4 n, C)),
    each evaluated at its own texel centres; ``samples`` per texel for the sampled part
    (default: see _default_samples); ``progress(done, total)`` counts mips.
    See the module docstring for the method.
    """
    as_choice("model", model, MODELS)
    as_choice("layout", layout, LAYOUTS)
    size, mips, samples = _budget.check_specular(_budget.check_env(env), size, mips, samples)
    with single_blas():
        return _prefilter(env, int(size), int(mips), model, samples, progress, layout)


def _prefilter(
    env: EnvMap,
    size: int,
    mips: int,
    model: str,
    samples: int | None,
    progress: Progress | None,
    layout: str,
) -> list[EnvMap]:
    work_size = _work_size(env, size)
    bright = _Bright(env)
    rest = np.array(env.data.reshape(-1, env.channels))
    rest[bright.index] = 0.0
    chain = _Chain(env.with_data(rest.reshape(env.data.shape)).to_cube(work_size))
    omega_p = 4.0 * np.pi / (6.0 * work_size * work_size)
    out: list[EnvMap] = []
    for k, n in enumerate(mip_sizes(size, mips)):
        if layout == "cube":
            dirs = cube_texel_directions(n)
            make: type[EnvMap] = CubeMap
        else:
            dirs = latlong_texel_directions(2 * n, 4 * n)
            make = LatLongMap
        flat = dirs.reshape(-1, 3)
        vals: NDArray[np.floating]
        if model == "ggx" and lobe_alpha(k, mips) == 0.0:
            vals = env.sample(flat, "nearest")
        else:
            count = samples if samples is not None else _default_samples(k)
            vals = _filtered(chain, bright, flat, model, k, mips, count, omega_p)
        out.append(make(vals.reshape(dirs.shape[:-1] + (env.channels,)).astype(np.float32)))
        if progress is not None:
            progress(k + 1, mips)
    return out


def _cell_grid(width: float) -> int:
    """Cells per cube-face edge about width / 2 wide at the face centre."""
    return int(min(1 << 12, max(1, np.ceil(_CELLS * np.pi / max(width, 1e-9)))))


def _exact(
    bright: _Bright, nrm: NDArray[np.float64], model: str, k: int, mips: int
) -> NDArray[np.float64]:
    """sum K(n.l) L dOmega / Z over the bright cells at normals (N, 3) -> (N, C).

    With many cells the normals are taken in tiles: cells farther than ``_FAR`` (or 12 lobe
    widths) from a tile are merged four times coarser per edge (their kernel varies slowly
    there; the error of a cell is second order in its size over its distance).
    """
    c = bright.weights.shape[1]
    if not len(bright):
        return np.zeros((nrm.shape[0], c))
    width = lobe_width(model, k, mips)
    g = _cell_grid(width)
    z = lobe_norm(model, k, mips)
    ids, cen, sums = bright.cells(g)
    if cen.shape[0] * nrm.shape[0] <= _DENSE or g < 8:
        return _kernel_sum(nrm, cen, sums / z, model, k, mips)
    # Cells four times coarser per edge, and the coarse cell holding each fine cell.
    gc = -(-g // 4)
    g = 4 * gc
    ids, cen, sums = bright.cells(g)
    cids, coarse, csums = bright.cells(gc)
    face, rest = np.divmod(ids, g * g)
    row, col = np.divmod(rest, g)
    parent = np.searchsorted(cids, (face * gc + row // 4) * gc + col // 4)
    far = max(_FAR, 12.0 * width)
    out = np.empty((nrm.shape[0], c))
    for idx in _tiles(nrm, 8.0 * width):
        tile = nrm[idx]
        centre = tile.sum(axis=0)
        centre /= np.linalg.norm(centre)
        radius = float(np.arccos(np.clip((tile @ centre).min(), -1.0, 1.0)))
        near = (coarse @ centre) > np.cos(min(np.pi, far + radius))
        fine = near[parent]
        part = _kernel_sum(tile, cen[fine], sums[fine] / z, model, k, mips)
        part += _kernel_sum(tile, coarse[~near], csums[~near] / z, model, k, mips)
        out[idx] = part
    return out


def _tiles(nrm: NDArray[np.float64], size: float) -> list[NDArray[np.intp]]:
    """Indices of the normals grouped by the cells of a cube about ``size`` wide."""
    g = max(1, int(np.ceil((np.pi / 2) / max(size, 1e-9))))
    face, s, t = cube_lookup(nrm)
    ids = (face * g + np.minimum((t * g).astype(np.intp), g - 1)) * g + np.minimum(
        (s * g).astype(np.intp), g - 1
    )
    order = np.argsort(ids, kind="stable")
    cuts = np.flatnonzero(np.diff(ids[order])) + 1
    return np.split(order, cuts)


def _kernel_sum(
    nrm: NDArray[np.float64],
    dirs: NDArray[np.float64],
    weights: NDArray[np.float64],
    model: str,
    k: int,
    mips: int,
) -> NDArray[np.float64]:
    """sum_j K(n_i . d_j) w_j: normals (N, 3), directions (M, 3), weights (M, C) -> (N, C)."""
    out = np.zeros((nrm.shape[0], weights.shape[1]))
    if dirs.shape[0] == 0:
        return out
    d32 = dirs.T.astype(np.float32)
    w32 = weights.astype(np.float32)
    n32 = nrm.astype(np.float32)
    step = max(1, _PAIRS // dirs.shape[0])
    for a in range(0, nrm.shape[0], step):
        out[a : a + step] = lobe_kernel(model, k, mips, n32[a : a + step] @ d32) @ w32
    return out


def _filtered(
    chain: _Chain,
    bright: _Bright,
    nrm: NDArray[np.float64],
    model: str,
    k: int,
    mips: int,
    count: int,
    omega_p: float,
) -> NDArray[np.float64]:
    """Exact bright part plus the sampled rest at normals (N, 3) -> (N, C).

    The rest is estimated twice, with two shifted sample patterns (:func:`_shift`);
    where the two estimates differ by more than ``_REFINE_TOL`` of the texel's luminance, the
    texel gets ``_REFINE`` more shifted patterns (all estimates averaged); at most
    ``_REFINE_SHARE`` of the texels, the largest gaps first.
    """
    exact = _exact(bright, nrm, model, k, mips)
    est = _sampled(chain, nrm, model, k, mips, count, omega_p)
    other = _sampled(chain, nrm, model, k, mips, count, omega_p, _shift(1, count))
    total = np.abs(luminance(0.5 * (est + other) + exact))
    gap = np.abs(luminance(est - other))
    ratio = gap / np.maximum(total, 1e-30)
    bad = np.flatnonzero(ratio > _REFINE_TOL)
    cap = int(_REFINE_SHARE * nrm.shape[0]) + 1
    if bad.size > cap:  # the worst first: bounded extra work
        bad = bad[np.argpartition(ratio[bad], -cap)[-cap:]]
    est += other
    if bad.size:
        more = np.zeros((bad.size, est.shape[1]))
        for r in range(2, 2 + _REFINE):
            more += _sampled(chain, nrm[bad], model, k, mips, count, omega_p, _shift(r, count))
        est[bad] += more
        est[bad] *= 2.0 / (2 + _REFINE)
    return 0.5 * est + exact


def _shift(r: int, count: int) -> tuple[float, float]:
    """Shift of the r-th sample pattern: (r / R2 mod 1) / count radially (within one stratum
    of the Hammersley set, so the patterns interleave) and r / golden ratio in azimuth."""
    return ((r * 0.7548776662466927) % 1.0 / count, (r * 0.5698402909980532) % 1.0)


def _frame(n: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tangent and bitangent of unit normals (k, 3) (Duff et al. 2017, branchless ONB)."""
    sign = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    bt = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bt


def _sampled(
    chain: _Chain,
    nrm: NDArray[np.float64],
    model: str,
    k: int,
    mips: int,
    count: int,
    omega_p: float,
    shift: tuple[float, float] = (0.0, 0.0),
) -> NDArray[np.float64]:
    """Filtered importance sampling of the chain at normals (N, 3) -> (N, C); ``shift``: the
    Cranley-Patterson rotation of the sample pattern (:func:`lobe_samples`)."""
    ldir, weight, pdf = lobe_samples(model, k, mips, count, shift)
    lod = 0.5 * np.log2(np.maximum(1.0 / (count * pdf * omega_p), 1e-30)) + _LOD_BIAS
    t, b = _frame(nrm)
    t32, b32, n32 = t.astype(np.float32), b.astype(np.float32), nrm.astype(np.float32)
    acc = np.zeros((nrm.shape[0], chain.c))
    per = max(1, _ELEMENTS // nrm.shape[0])  # samples per vectorised batch
    for a in range(0, ldir.shape[0], per):
        ld = ldir[a : a + per].astype(np.float32)
        # Sample-major order: consecutive lookups are neighbouring texels (cache-friendly).
        d = np.stack(
            [
                (
                    t32[None, :, i] * ld[:, None, 0]
                    + b32[None, :, i] * ld[:, None, 1]
                    + n32[None, :, i] * ld[:, None, 2]
                ).reshape(-1)
                for i in range(3)
            ],
            axis=1,
        )
        vals = chain.sample(d, np.repeat(lod[a : a + per], nrm.shape[0]))
        wj = weight[a : a + per].astype(np.float32)
        for ch, v in enumerate(vals):
            acc[:, ch] += wj @ v.reshape(ld.shape[0], nrm.shape[0])
    return acc / float(weight.sum())


def cube_to_latlong(cube: CubeMap, height: int | None = None) -> LatLongMap:
    """Resample a cube to a lat-long (height, 2 height) with seamless bilinear filtering
    (the envmap sampler); height defaults to 2 x the face edge."""
    h = 2 * cube.size if height is None else int(height)
    d = latlong_texel_directions(h, 2 * h)
    return LatLongMap(cube.sample(d.reshape(-1, 3)).reshape(h, 2 * h, cube.channels))


def brdf_lut(size: int = 128, samples: int = 512) -> NDArray[np.float32]:
    """Split-sum DFG table for GGX: (size, size, 2) float32, channels (scale, bias).

    Column i is n.v = (i + 0.5) / size, row j is roughness (j + 0.5) / size; the specular
    reflectance of a surface with F0 is then F0 * scale + bias (Karis 2013). Smith G with the
    Schlick-GGX form and k = alpha / 2 (alpha = roughness^2), Schlick Fresnel weight
    (1 - v.h)^5, ``samples`` Hammersley importance samples of the GGX normal distribution.
    """
    size, samples = _budget.check_lut(size, samples)
    c = (np.arange(size) + 0.5) / size
    u = hammersley(samples)
    phi = 2.0 * np.pi * u[:, 1]
    out = np.zeros((size, size, 2), dtype=np.float64)
    nv = c[None, :]  # (1, size)
    v = np.stack([np.sqrt(1.0 - nv**2), np.zeros_like(nv), nv], axis=-1)  # (1, size, 3)
    for j, r in enumerate(c):
        alpha = r * r
        cos_h = np.sqrt((1.0 - u[:, 0]) / (1.0 + (alpha * alpha - 1.0) * u[:, 0]))
        sin_h = np.sqrt(np.maximum(0.0, 1.0 - cos_h**2))
        h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)  # (S, 3)
        vh = v[0] @ h.T  # (size, S)
        l_z = 2.0 * vh * h[None, :, 2] - nv.T
        k = alpha / 2.0
        ok = l_z > 0
        nl = np.where(ok, l_z, 0.0)
        g1v = nv.T / (nv.T * (1.0 - k) + k)
        g1l = nl / (nl * (1.0 - k) + k)
        gvis = np.where(ok, g1v * g1l * np.maximum(vh, 0.0) / (h[None, :, 2] * nv.T), 0.0)
        fc = (1.0 - np.clip(vh, 0.0, 1.0)) ** 5
        out[j, :, 0] = ((1.0 - fc) * gvis).mean(axis=1)
        out[j, :, 1] = (fc * gvis).mean(axis=1)
    return out.astype(np.float32)
