"""CPU-side inputs of the environment shaders: cube, irradiance, SH, lights, prefilter, LUT.

Each function turns an EnvMap into the plain arrays the GLSL programs take (cube arrays
(6, N, N, 3), 9 SH irradiance coefficients (9, 3), lights (k, 3) + (k, 3), a list of
prefiltered cubes, a (H, W, 2) split-sum table). They are computed once per environment and
cached by the renderer.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..conventions import SH_BAND_FACTORS
from ..envmap import CubeMap, EnvMap, LatLongMap, cube_texel_directions
from ..shade.lambert import sh9_basis

__all__ = [
    "env_cube",
    "sh9_irradiance",
    "irradiance_cube",
    "directional_lights",
    "specular_levels",
    "split_sum_lut",
    "brightest_direction",
]


def env_cube(env: EnvMap, size: int | None = None) -> CubeMap:
    """The environment as a cube of ``size`` (default: a power of two near width / 4)."""
    if isinstance(env, CubeMap) and (size is None or size == env.size):
        return env
    if size is None:
        w = env.data.shape[1]
        size = int(max(16, min(1024, 2 ** round(np.log2(max(w, 4) / 4)))))
    return env.to_cube(size)


def sh9_irradiance(env: EnvMap) -> NDArray[np.float64]:
    """Irradiance SH coefficients E_lm = A_l L_lm, (9, 3), from the map's texels.

    L_lm = sum over texels of L Y_lm dω (exact solid angles); A_l from the conventions.
    """
    d = env.directions().reshape(-1, 3)
    w = env.solid_angles().reshape(-1)
    rad = env.data[..., :3].reshape(-1, 3).astype(np.float64)
    coeffs = sh9_basis(d).T @ (rad * w[:, None])
    band = np.array([SH_BAND_FACTORS[0]] + [SH_BAND_FACTORS[1]] * 3 + [SH_BAND_FACTORS[2]] * 5)
    return coeffs * band[:, None]


def irradiance_cube(env: EnvMap, size: int = 32) -> CubeMap:
    """Irradiance E(n) on a cube of ``size`` (the lecture's "second environment map").

    Computed from the order-2 SH expansion (Ramamoorthi & Hanrahan 2001), whose error for
    Lambertian irradiance is below 3 % on average for natural lighting.
    """
    e = sh9_basis(cube_texel_directions(size)) @ sh9_irradiance(env)
    return CubeMap(np.maximum(e, 0.0).astype(np.float32))


def _latlong(env: EnvMap, height: int) -> LatLongMap:
    if isinstance(env, LatLongMap) and env.data.shape[0] == height:
        return env
    from ..envmap.latlong import latlong_texel_directions

    d = latlong_texel_directions(height, 2 * height)
    return LatLongMap(env.sample(d)[..., :3])


def directional_lights(
    env: EnvMap, count: int = 16, height: int = 128
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Median-cut lights (Debevec 2005): directions (k, 3) unit and intensities (k, 3).

    The lat-long map (resampled to ``height`` rows) is split recursively, each time cutting
    the region of most energy across its longer side (width scaled by sin(theta)) so that both
    halves hold equal luminance x solid angle; each final region becomes one light at its
    energy centroid carrying its summed L dω (so sum_j i_j max(0, d_j . n) approximates E(n)).
    """
    ll = _latlong(env, height)
    rad = ll.data[..., :3].astype(np.float64)
    omega = ll.solid_angles()
    lum = (rad @ np.array([0.2126, 0.7152, 0.0722])) * omega
    energy = rad * omega[..., None]
    dirs = ll.directions()
    h, w = lum.shape
    sin_t = np.sin(np.pi * (np.arange(h) + 0.5) / h)
    sat = np.zeros((h + 1, w + 1))
    sat[1:, 1:] = lum.cumsum(0).cumsum(1)

    def total(r0: int, r1: int, c0: int, c1: int) -> float:
        return float(sat[r1, c1] - sat[r0, c1] - sat[r1, c0] + sat[r0, c0])

    regions = [(0, h, 0, w)]
    while len(regions) < count:
        sizes = [(r1 - r0) * (c1 - c0) for r0, r1, c0, c1 in regions]
        cand = [i for i, s in enumerate(sizes) if s > 1]
        if not cand:
            break
        k = max(cand, key=lambda i: total(*regions[i]))
        r0, r1, c0, c1 = regions.pop(k)
        mid_sin = sin_t[(r0 + r1) // 2]
        if (c1 - c0) * mid_sin >= (r1 - r0) and c1 - c0 > 1 or r1 - r0 == 1:
            cum = sat[r1, c0 + 1 : c1 + 1] - sat[r0, c0 + 1 : c1 + 1] - sat[r1, c0] + sat[r0, c0]
            cut = c0 + 1 + int(np.searchsorted(cum[:-1], cum[-1] / 2.0))
            cut = min(max(cut, c0 + 1), c1 - 1)
            regions += [(r0, r1, c0, cut), (r0, r1, cut, c1)]
        else:
            cum = sat[r0 + 1 : r1 + 1, c1] - sat[r0 + 1 : r1 + 1, c0] - sat[r0, c1] + sat[r0, c0]
            cut = r0 + 1 + int(np.searchsorted(cum[:-1], cum[-1] / 2.0))
            cut = min(max(cut, r0 + 1), r1 - 1)
            regions += [(r0, cut, c0, c1), (cut, r1, c0, c1)]
    out_d = np.zeros((len(regions), 3))
    out_i = np.zeros((len(regions), 3))
    for j, (r0, r1, c0, c1) in enumerate(regions):  # one entry per light (k <= 256)
        wgt = lum[r0:r1, c0:c1]
        dd = dirs[r0:r1, c0:c1].reshape(-1, 3)
        m = (wgt.reshape(-1, 1) * dd).sum(0) if wgt.sum() > 0 else dd.mean(0)
        out_d[j] = m / max(np.linalg.norm(m), 1e-12)
        out_i[j] = energy[r0:r1, c0:c1].reshape(-1, 3).sum(0)
    return out_d, out_i


def _ggx_prefilter(src: CubeMap, size: int, roughness: float) -> CubeMap:
    """Brute-force GGX prefilter with n = v = r (Karis 2013): sum L D(n.h) (n.l) dω / sum."""
    ld = src.directions().reshape(-1, 3)
    lw = src.solid_angles().reshape(-1)
    lrad = src.data[..., :3].reshape(-1, 3).astype(np.float64)
    out_d = cube_texel_directions(size).reshape(-1, 3)
    a2 = max(roughness, 1e-3) ** 4
    res = np.empty((len(out_d), 3))
    step = max(1, 4_000_000 // len(ld))
    for s in range(0, len(out_d), step):  # chunks of output texels, vectorized inside
        r = out_d[s : s + step]
        nl = r @ ld.T
        nh2 = np.clip((1.0 + nl) / 2.0, 0.0, 1.0)  # (n.h)^2 for h = normalize(n + l)
        dggx = a2 / (np.pi * (nh2 * (a2 - 1.0) + 1.0) ** 2)
        wgt = dggx * np.maximum(nl, 0.0) * lw
        res[s : s + step] = (wgt @ lrad) / np.maximum(wgt.sum(1, keepdims=True), 1e-30)
    return CubeMap(res.reshape(6, size, size, 3).astype(np.float32))


def specular_levels(env: EnvMap, levels: int = 6, size: int = 128) -> list[CubeMap]:
    """Prefiltered radiance for roughness k / (levels - 1); level 0 is the map itself.

    Level k >= 1 has faces of max(8, size >> (k + 1)) texels, filtered from a source cube twice
    as fine (at most 64), which resolves the narrowest lobe (roughness 1 / (levels - 1)).
    """
    base = env_cube(env, size)
    out = [base]
    for k in range(1, levels):
        rough = k / (levels - 1)
        n = max(8, size >> (k + 1))
        src = env_cube(env, max(16, min(64, 2 * n)))
        out.append(_ggx_prefilter(src, n, rough))
    return out


def _hammersley(n: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    i = np.arange(n, dtype=np.uint32)
    b = i.copy()
    b = ((b << 16) | (b >> 16)) & 0xFFFFFFFF
    b = ((b & 0x55555555) << 1) | ((b & 0xAAAAAAAA) >> 1)
    b = ((b & 0x33333333) << 2) | ((b & 0xCCCCCCCC) >> 2)
    b = ((b & 0x0F0F0F0F) << 4) | ((b & 0xF0F0F0F0) >> 4)
    b = ((b & 0x00FF00FF) << 8) | ((b & 0xFF00FF00) >> 8)
    return (i + 0.5) / n, b.astype(np.float64) / 2.0**32


def split_sum_lut(size: int = 32, samples: int = 512) -> NDArray[np.float32]:
    """Split-sum BRDF table (Karis 2013): (size, size, 2) scale A and bias B.

    Columns: n . v at texel centres; rows: roughness. GGX importance sampling with
    Hammersley points, Smith-Schlick G with k = alpha / 2, alpha = roughness^2.
    """
    c = (np.arange(size) + 0.5) / size
    rough, nv = np.meshgrid(c, c, indexing="ij")
    alpha = rough**2
    u1, u2 = _hammersley(samples)
    cos_h = np.sqrt((1.0 - u2) / (1.0 + (alpha[..., None] ** 2 - 1.0) * u2))
    sin_h = np.sqrt(1.0 - cos_h**2)
    phi = 2.0 * np.pi * u1
    hx, hz = sin_h * np.cos(phi), cos_h
    vx, vz = np.sqrt(1.0 - nv**2)[..., None], nv[..., None]
    vh = vx * hx + vz * hz
    lz = 2.0 * vh * hz - vz
    ok = lz > 0
    k = alpha[..., None] / 2.0

    def g1(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return x / (x * (1.0 - k) + k)

    g = g1(vz) * g1(np.maximum(lz, 1e-8))
    gvis = np.where(ok, g * np.maximum(vh, 0.0) / (hz * vz), 0.0)
    fc = (1.0 - np.maximum(vh, 0.0)) ** 5
    a = ((1.0 - fc) * gvis).mean(-1)
    b = (fc * gvis).mean(-1)
    return np.stack([a, b], -1).astype(np.float32)


def brightest_direction(env: EnvMap) -> NDArray[np.float64]:
    """Unit direction of the brightest texel of the map averaged to an 8 x 8 cube."""
    small = env_cube(env, 8) if not (isinstance(env, CubeMap) and env.size == 8) else env
    lum = small.data[..., :3] @ np.array([0.2126, 0.7152, 0.0722], np.float32)
    idx = np.unravel_index(int(np.argmax(lum)), lum.shape)
    return np.asarray(small.directions()[idx], np.float64)
