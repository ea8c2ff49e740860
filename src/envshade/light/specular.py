"""Prefiltered specular environment maps and the split-sum BRDF lookup table.

``prefilter_specular`` builds a cube mip chain: mip k (face edge max(1, size >> k)) holds the
environment convolved with a specular lobe,

- ``ggx``: roughness r_k = k / (mips - 1), alpha = r_k^2, the split-sum approximation with
  n = v = r (Karis 2013, "Real Shading in Unreal Engine 4"): mip k at direction n is
  integral L(l) D(h) (n.l)+ dl / integral D(h) (n.l)+ dl, h = normalize(n + l). Mip 0
  (roughness 0) is the source resampled to the cube (:func:`source_cube`), unfiltered.
- ``phong``: (r.l)^e lobes and ``blinn``: (n.h)^(4 e) lobes weighted by (n.l)+, with cmft's
  exponents e_k = 2^(10 g_k + 1), gloss g_k = 1 - k / (mips - 1) (2048 at mip 0, 2 at the last);
  every mip, mip 0 included, is filtered (cmft parity).

Filtered importance sampling (Krivanek & Colbert 2008, GPU Gems 3 ch. 20): the same
Hammersley samples of the lobe are used for every texel; sample j, whose pdf in l is p_j, reads
(bilinearly) the source cube's box-filtered mip level nearest to 0.5 log2(Omega_s / Omega_p),
where Omega_s = 1 / (S p_j) and Omega_p = 4 pi / (6 size^2), so a few dozen samples give a smooth,
firefly-free result. Estimates are normalised by their weights, so a constant environment is
returned exactly (white furnace).

Seams: each mip of the source chain is stored with a one-texel border copied from the
neighbouring faces, so bilinear taps never clamp at a face edge and the filtered result is
continuous across edges in every mip.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..conventions import CUBE_MAJOR_AXIS, CUBE_MAJOR_SIGN, CUBE_SC, CUBE_TC
from ..envmap import CubeMap, EnvMap, LatLongMap, cube_direction, sample_latlong
from ._blas import single_blas

__all__ = [
    "MODELS",
    "prefilter_specular",
    "brdf_lut",
    "ggx_reference",
    "hammersley",
    "mip_sizes",
    "cube_to_latlong",
    "source_cube",
    "lobe_reference",
    "phong_exponent",
]

MODELS = ("ggx", "phong", "blinn")

Progress = Callable[[int, int], None]


def hammersley(n: int) -> NDArray[np.float64]:
    """The n-point Hammersley set in [0, 1)^2: (i / n, radical inverse base 2 of i), (n, 2)."""
    i = np.arange(n, dtype=np.uint64)
    b = i.copy()
    b = ((b & np.uint64(0x55555555)) << np.uint64(1)) | (
        (b & np.uint64(0xAAAAAAAA)) >> np.uint64(1)
    )
    b = ((b & np.uint64(0x33333333)) << np.uint64(2)) | (
        (b & np.uint64(0xCCCCCCCC)) >> np.uint64(2)
    )
    b = ((b & np.uint64(0x0F0F0F0F)) << np.uint64(4)) | (
        (b & np.uint64(0xF0F0F0F0)) >> np.uint64(4)
    )
    b = ((b & np.uint64(0x00FF00FF)) << np.uint64(8)) | (
        (b & np.uint64(0xFF00FF00)) >> np.uint64(8)
    )
    b = ((b << np.uint64(16)) | (b >> np.uint64(16))) & np.uint64(0xFFFFFFFF)
    return np.stack([i.astype(np.float64) / n, b.astype(np.float64) / 2.0**32], axis=1)


def _frame(n: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tangent and bitangent of unit normals (k, 3) (Duff et al. 2017, branchless ONB)."""
    sign = np.where(n[:, 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[:, 2])
    b = n[:, 0] * n[:, 1] * a
    t = np.stack([1.0 + sign * n[:, 0] ** 2 * a, sign * b, -sign * n[:, 0]], axis=1)
    bt = np.stack([b, sign + n[:, 1] ** 2 * a, -n[:, 1]], axis=1)
    return t, bt


def _ggx_d(cos_h: NDArray[np.float64], alpha: float) -> NDArray[np.float64]:
    a2 = alpha * alpha
    k = cos_h * cos_h * (a2 - 1.0) + 1.0
    return a2 / (np.pi * k * k)


def mip_sizes(size: int, mips: int) -> list[int]:
    """Face edges of the chain: max(1, size >> k) for k < mips."""
    return [max(1, int(size) >> k) for k in range(int(mips))]


class _Chain:
    """Box-filtered cube mip chain with one-texel borders taken from the neighbouring faces.

    All padded levels live in one flat (texels, C) array so that a lookup can read a different
    level for every element.
    """

    def __init__(self, base: NDArray[np.float32]) -> None:
        levels = [np.asarray(base, dtype=np.float32)]
        while levels[-1].shape[1] > 1 and levels[-1].shape[1] % 2 == 0:
            a = levels[-1]
            n = a.shape[1]
            levels.append(a.reshape(6, n // 2, 2, n // 2, 2, -1).mean(axis=(2, 4)))
        self.c = base.shape[-1]
        self.sizes = np.array([lv.shape[1] for lv in levels], dtype=np.intp)
        padded = [self._pad(lv).reshape(-1, self.c) for lv in levels]
        self.offsets = np.concatenate([[0], np.cumsum([p.shape[0] for p in padded])[:-1]])
        flat = np.concatenate(padded, axis=0)
        self.planes = [np.ascontiguousarray(flat[:, ch]) for ch in range(self.c)]

    @staticmethod
    def _pad(a: NDArray[np.float32]) -> NDArray[np.float32]:
        n = a.shape[1]
        out = np.empty((6, n + 2, n + 2, a.shape[-1]), dtype=np.float32)
        out[:, 1:-1, 1:-1] = a
        c = (np.arange(-1, n + 1) + 0.5) / n
        t, s = np.meshgrid(c, c, indexing="ij")
        ring = np.zeros((n + 2, n + 2), dtype=bool)
        ring[[0, -1], :] = True
        ring[:, [0, -1]] = True
        cube = CubeMap(a)
        for f in range(6):
            d = cube_direction(np.full(int(ring.sum()), f), s[ring], t[ring])
            out[f][ring] = cube.sample(d, "nearest")
        return out

    def sample(
        self,
        x: NDArray[np.floating],
        y: NDArray[np.floating],
        z: NDArray[np.floating],
        lod: NDArray,
    ) -> list[NDArray[np.float32]]:
        """Lookup of directions given as planar x, y, z (k,) at levels of detail (k,).

        Returns one (k,) array per channel. Face selection follows the OpenGL table in
        ``conventions`` (ties: X before Y before Z, a zero major component is positive).
        """
        ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
        is_x = (ax >= ay) & (ax >= az)
        is_y = ~is_x & (ay >= az)
        ma = np.where(is_x, x, np.where(is_y, y, z))
        neg = ma < 0
        sg = np.where(neg, -1.0, 1.0).astype(x.dtype)
        sc = np.where(is_x, -sg * z, np.where(is_y, x, sg * x))
        tc = np.where(is_y, sg * z, -y)
        inv = 0.5 / np.maximum(np.abs(ma), 1e-30)
        s = sc * inv + 0.5
        t = tc * inv + 0.5
        face = 2 * np.where(is_x, 0, np.where(is_y, 1, 2)) + neg
        # The nearest level (no blend between two): the level of a sample depends only on
        # its pdf, the same for every texel, so this adds no spatial seams, and over the
        # dozens of samples per texel it is as accurate as trilinear at half the cost.
        top = len(self.sizes) - 1
        level = np.clip(np.rint(lod), 0, top).astype(np.intp)
        return self._bilinear(face, s, t, level)

    def _bilinear(self, face, s, t, level):  # type: ignore[no-untyped-def]
        n = self.sizes[level]
        p = n + 2
        x = s * n + 0.5
        y = t * n + 0.5
        x0 = np.clip(np.floor(x).astype(np.intp), 0, p - 2)
        y0 = np.clip(np.floor(y).astype(np.intp), 0, p - 2)
        fx = (x - x0).astype(np.float32)
        fy = (y - y0).astype(np.float32)
        i00 = self.offsets[level] + (face * p + y0) * p + x0
        i01 = i00 + 1
        i10 = i00 + p
        i11 = i10 + 1
        out = []
        for plane in self.planes:
            v00 = np.take(plane, i00)
            v01 = np.take(plane, i01)
            v10 = np.take(plane, i10)
            v11 = np.take(plane, i11)
            top = v00 + fx * (v01 - v00)
            bot = v10 + fx * (v11 - v10)
            out.append(top + fy * (bot - top))
        return out


def _lobe_samples(
    model: str, k: int, mips: int, count: int
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Local directions l (S, 3) around n = +z, weights (S,), and pdfs in l (S,)."""
    u = hammersley(count)
    phi = 2.0 * np.pi * u[:, 1]
    if model == "ggx":
        alpha = (k / (mips - 1)) ** 2 if mips > 1 else 0.0
        alpha = max(alpha, 1e-4)
        cos_h = np.sqrt((1.0 - u[:, 0]) / (1.0 + (alpha * alpha - 1.0) * u[:, 0]))
        pdf_h = _ggx_d(cos_h, alpha) * cos_h
    else:
        e = phong_exponent(k, mips)
        if model == "phong":
            cos_l = (1.0 - u[:, 0]) ** (1.0 / (e + 1.0))
            sin_l = np.sqrt(np.maximum(0.0, 1.0 - cos_l**2))
            ldir = np.stack([sin_l * np.cos(phi), sin_l * np.sin(phi), cos_l], axis=1)
            pdf = (e + 1.0) / (2.0 * np.pi) * cos_l**e
            return ldir, np.ones(count), pdf
        e = 4.0 * e
        cos_h = (1.0 - u[:, 0]) ** (1.0 / (e + 1.0))
        pdf_h = (e + 1.0) / (2.0 * np.pi) * cos_h**e
    sin_h = np.sqrt(np.maximum(0.0, 1.0 - cos_h**2))
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=1)
    ldir = 2.0 * cos_h[:, None] * h - np.array([0.0, 0.0, 1.0])
    ndl = ldir[:, 2]
    pdf = pdf_h / (4.0 * cos_h)  # v = n: v.h = n.h
    keep = ndl > 0
    return ldir[keep], ndl[keep], pdf[keep]


#: Lookups per vectorised batch in the filter (bounds its temporaries to about 100 MiB).
_ELEMENTS = 1 << 20


def _default_samples(k: int) -> int:
    """Samples for mip k: 16 at mip 0 (Phong/Blinn only: the narrowest lobe, read from the
    finest mips), 32 at mip 1, three times more per mip, at most 1024."""
    if k == 0:
        return 16
    return int(min(1024, 32 * 3 ** (k - 1)))


def prefilter_specular(
    env: EnvMap,
    size: int = 256,
    mips: int = 9,
    model: str = "ggx",
    samples: int | None = None,
    progress: Progress | None = None,
) -> list[CubeMap]:
    """Prefiltered specular cube mip chain of ``env``: ``mips`` CubeMaps, edges size >> k.

    ``samples`` per texel (default 16 at mip 0, 32 at mip 1, x3 per mip up to 1024);
    ``progress(done, total)`` counts mips. See the module docstring for lobes and seams.
    """
    if model not in MODELS:
        raise ValueError(f"unknown specular model {model!r}: use one of {', '.join(MODELS)}")
    if size < 1 or mips < 1:
        raise ValueError(f"need size >= 1 and mips >= 1, got size={size}, mips={mips}")
    if size & (size - 1):
        raise ValueError(f"specular size must be a power of two, got {size}")
    with single_blas():
        return _prefilter(env, size, mips, model, samples, progress)


def _cube_dirs(size: int) -> NDArray[np.float64]:
    """Unit texel-centre directions (6, size, size, 3), from the OpenGL table per face."""
    c = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    tc, sc = np.meshgrid(c, c, indexing="ij")
    inv = 1.0 / np.sqrt(1.0 + sc * sc + tc * tc)
    out = np.empty((6, size, size, 3))
    for f in range(6):
        out[f, ..., CUBE_MAJOR_AXIS[f]] = CUBE_MAJOR_SIGN[f] * inv
        out[f, ..., CUBE_SC[f, 0]] = CUBE_SC[f, 1] * sc * inv
        out[f, ..., CUBE_TC[f, 0]] = CUBE_TC[f, 1] * tc * inv
    return out


def source_cube(env: EnvMap, size: int) -> CubeMap:
    """The source resampled to the ``size``^2 cube that mip 0 holds and the filter reads.

    A cube of that size is used as it is. A lat-long is first box-filtered 2 x 2 while its
    texels are under half a cube texel wide (W > 8 size), then sampled bilinearly at the cube
    texel centres (fast, and enough: the filter reads box-filtered mips of it). Other layouts
    go through ``env.to_cube`` (envshade.envmap.convert).
    """
    if isinstance(env, CubeMap) and env.size == size:
        return env
    if isinstance(env, LatLongMap):
        img = env.data
        while img.shape[1] > 8 * size and img.shape[0] % 2 == 0 and img.shape[1] % 2 == 0:
            h, w, c = img.shape
            img = img.reshape(h // 2, 2, w // 2, 2, c).mean(axis=(1, 3))
        d = _cube_dirs(size)
        return CubeMap(sample_latlong(img, d.reshape(-1, 3)).reshape(6, size, size, -1))
    return env.to_cube(size)


def _prefilter(
    env: EnvMap,
    size: int,
    mips: int,
    model: str,
    samples: int | None,
    progress: Progress | None,
) -> list[CubeMap]:
    base = source_cube(env, int(size))
    chain = _Chain(base.data)
    omega_p = 4.0 * np.pi / (6.0 * size * size)
    out: list[CubeMap] = []
    sizes = mip_sizes(size, mips)
    for k, n in enumerate(sizes):
        if k == 0 and model == "ggx":
            out.append(CubeMap(base.data))
        else:
            out.append(CubeMap(_filter(chain, n, model, k, mips, samples, omega_p)))
        if progress is not None:
            progress(k + 1, mips)
    return out


def _filter(
    chain: _Chain,
    n: int,
    model: str,
    k: int,
    mips: int,
    samples: int | None,
    omega_p: float,
) -> NDArray[np.float32]:
    count = samples if samples is not None else _default_samples(k)
    ldir, weight, pdf = _lobe_samples(model, k, mips, count)
    lod = 0.5 * np.log2(np.maximum(1.0 / (count * pdf * omega_p), 1e-30))
    nrm = _cube_dirs(n).reshape(-1, 3)
    t, b = _frame(nrm)
    t32, b32, n32 = t.astype(np.float32), b.astype(np.float32), nrm.astype(np.float32)
    acc = np.zeros((nrm.shape[0], chain.c))
    per = max(1, _ELEMENTS // nrm.shape[0])  # samples per vectorised batch
    for a in range(0, ldir.shape[0], per):
        ld = ldir[a : a + per].astype(np.float32)
        # Sample-major order: consecutive lookups are neighbouring texels (cache-friendly).
        x, y, z = (
            (
                t32[None, :, i] * ld[:, None, 0]
                + b32[None, :, i] * ld[:, None, 1]
                + n32[None, :, i] * ld[:, None, 2]
            ).reshape(-1)
            for i in range(3)
        )
        lv = np.repeat(lod[a : a + per], nrm.shape[0])
        vals = chain.sample(x, y, z, lv)
        wj = weight[a : a + per].astype(np.float32)
        for ch, v in enumerate(vals):
            acc[:, ch] += wj @ v.reshape(ld.shape[0], nrm.shape[0])
    return (acc / float(weight.sum())).reshape(6, n, n, chain.c).astype(np.float32)


def cube_to_latlong(cube: CubeMap, height: int | None = None) -> LatLongMap:
    """Resample a cube to a lat-long (height, 2 height) with seamless bilinear filtering.

    height defaults to 2 x the face edge. Bilinear taps across a face edge read the
    neighbouring face (see :class:`_Chain`), so the result has no seams.
    """
    h = 2 * cube.size if height is None else int(height)
    d = LatLongMap(np.zeros((h, 2 * h, 1), np.float32)).directions().reshape(-1, 3)
    chain = _Chain(cube.data)
    chain.sizes = chain.sizes[:1]
    vals = chain.sample(d[:, 0], d[:, 1], d[:, 2], np.zeros(d.shape[0]))
    return LatLongMap(np.stack(vals, axis=-1).reshape(h, 2 * h, cube.channels))


def ggx_reference(env: EnvMap, direction: NDArray, roughness: float) -> NDArray[np.float64]:
    """Brute-force split-sum GGX prefilter at one direction over every texel of ``env``: (C,).

    sum L(l) D(h) (n.l)+ dOmega / sum D(h) (n.l)+ dOmega with n = v = direction.
    """
    n = np.asarray(direction, dtype=np.float64)
    n = n / np.linalg.norm(n)
    d = env.directions().reshape(-1, 3)
    sa = env.solid_angles().reshape(-1)
    ndl = d @ n
    h = d + n
    h /= np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-30)
    alpha = max(roughness * roughness, 1e-4)
    w = np.where(ndl > 0, _ggx_d(h @ n, alpha) * ndl * sa, 0.0)
    return (w[:, None] * env.data.reshape(-1, env.channels)).sum(axis=0) / w.sum()


def phong_exponent(k: int, mips: int) -> float:
    """cmft's Phong exponent of mip k: 2^(10 g + 1), gloss g = 1 - k / (mips - 1)."""
    gloss = 1.0 - k / (mips - 1) if mips > 1 else 1.0
    return float(2.0 ** (10.0 * gloss + 1.0))


def lobe_reference(
    env: EnvMap, direction: NDArray, model: str, k: int, mips: int
) -> NDArray[np.float64]:
    """Brute-force value of mip k (of ``mips``) at one direction, over every texel: (C,).

    ggx: weight D(h) (n.l)+ with roughness k / (mips - 1); phong: (r.l)+^e; blinn:
    (n.h)^(4 e) (n.l)+, e = :func:`phong_exponent`; normalised by the summed weights.
    """
    if model == "ggx":
        return ggx_reference(env, direction, k / (mips - 1) if mips > 1 else 0.0)
    n = np.asarray(direction, dtype=np.float64)
    n = n / np.linalg.norm(n)
    d = env.directions().reshape(-1, 3)
    sa = env.solid_angles().reshape(-1)
    ndl = d @ n
    e = phong_exponent(k, mips)
    if model == "phong":
        w = np.where(ndl > 0, np.maximum(ndl, 0.0) ** e * sa, 0.0)
    else:
        h = d + n
        h /= np.maximum(np.linalg.norm(h, axis=1, keepdims=True), 1e-30)
        w = np.where(ndl > 0, np.maximum(h @ n, 0.0) ** (4.0 * e) * ndl * sa, 0.0)
    return (w[:, None] * env.data.reshape(-1, env.channels)).sum(axis=0) / w.sum()


def brdf_lut(size: int = 128, samples: int = 512) -> NDArray[np.float32]:
    """Split-sum DFG table for GGX: (size, size, 2) float32, channels (scale, bias).

    Column i is n.v = (i + 0.5) / size, row j is roughness (j + 0.5) / size; the specular
    reflectance of a surface with F0 is then F0 * scale + bias (Karis 2013). Smith G with the
    Schlick-GGX form and k = alpha / 2 (alpha = roughness^2), Schlick Fresnel weight
    (1 - v.h)^5, ``samples`` Hammersley importance samples of the GGX normal distribution.
    """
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
