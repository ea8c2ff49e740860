"""Prefiltered specular mips and the BRDF table."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import dblquad

from envshade.envmap import CubeMap, LatLongMap, cube_lookup
from envshade.light import brdf_lut, cube_to_latlong, ggx_reference, prefilter_specular
from envshade.light.specular import lobe_reference, mip_sizes, source_cube


def _smooth() -> LatLongMap:
    d = LatLongMap(np.zeros((96, 192, 3), np.float32)).directions()
    a = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])
    f = 1.5 + d[..., 0] + 0.8 * np.exp(8.0 * (d @ a - 1.0))
    return LatLongMap((f[..., None] * np.array([1.0, 0.7, 0.4])).astype(np.float32))


@pytest.mark.parametrize("model", ["ggx", "phong", "blinn"])
def test_white_furnace_every_mip(model: str) -> None:
    env = LatLongMap(np.full((16, 32, 3), 2.5, np.float32))
    mips = prefilter_specular(env, 16, 5, model)
    assert [m.size for m in mips] == mip_sizes(16, 5) == [16, 8, 4, 2, 1]
    for m in mips:
        np.testing.assert_allclose(m.data, 2.5, rtol=1e-5)


def test_roughness_zero_mip_is_the_source() -> None:
    src = CubeMap(np.random.default_rng(0).random((6, 16, 16, 3)).astype(np.float32))
    mips = prefilter_specular(src, 16, 3)
    np.testing.assert_array_equal(mips[0].data, src.data)
    env = _smooth()
    mip0 = prefilter_specular(env, 16, 2)[0]
    np.testing.assert_array_equal(mip0.data, source_cube(env, 16).data)
    ref = env.sample(mip0.directions().reshape(-1, 3)).reshape(mip0.data.shape)
    np.testing.assert_allclose(mip0.data, ref, rtol=0.02)


def test_ggx_mips_match_brute_force_convolution_within_2_percent() -> None:
    env = _smooth()
    mips = prefilter_specular(env, 64, 7)
    rng = np.random.default_rng(2)
    for k in (1, 2, 3, 4, 6):
        cube = mips[k]
        dirs = cube.directions().reshape(-1, 3)
        vals = cube.data.reshape(-1, 3)
        idx = rng.choice(len(dirs), min(12, len(dirs)), replace=False)
        ref = np.array([ggx_reference(env, dirs[i], k / 6) for i in idx])
        np.testing.assert_allclose(vals[idx], ref, rtol=0.02, err_msg=f"mip {k}")


def test_no_seams_at_face_edges() -> None:
    env = _smooth()
    for model in ("ggx", "phong"):
        for cube in prefilter_specular(env, 32, 6, model)[1:5]:
            n = cube.size
            dirs = cube.directions()
            jumps, steps = [], []
            for f in range(6):
                # Texels on the right edge of the face and their neighbours across it.
                inner = cube.data[f, :, -1]
                prev = cube.data[f, :, -2] if n > 1 else inner
                step = dirs[f, :, -1] - (dirs[f, :, -2] if n > 1 else dirs[f, :, -1] * 0)
                beyond = dirs[f, :, -1] + (step if n > 1 else 0)
                face, s, t = cube_lookup(beyond)
                i = np.minimum((s * n).astype(int), n - 1)
                j = np.minimum((t * n).astype(int), n - 1)
                across = cube.data[face, j, i]
                jumps.append(np.abs(across - inner).max())
                steps.append(np.abs(inner - prev).max())
            # A seam shows as a jump across the edge much larger than the step inside it.
            assert max(jumps) <= 3.0 * max(steps) + 1e-4, (model, n, max(jumps), max(steps))


@pytest.mark.parametrize("model", ["phong", "blinn"])
def test_phong_and_blinn_mips_match_brute_force_within_2_percent(model: str) -> None:
    env = _smooth()
    mips = prefilter_specular(env, 32, 6, model)
    rng = np.random.default_rng(4)
    for k in (0, 2, 5):
        cube = mips[k]
        dirs = cube.directions().reshape(-1, 3)
        idx = rng.choice(len(dirs), min(12, len(dirs)), replace=False)
        ref = np.array([lobe_reference(env, dirs[i], model, k, 6) for i in idx])
        np.testing.assert_allclose(cube.data.reshape(-1, 3)[idx], ref, rtol=0.02)


def test_edge_texels_match_brute_force() -> None:
    env = _smooth()
    mips = prefilter_specular(env, 32, 6)
    for k in (1, 3, 5):
        c = mips[k]
        n = c.size
        edge = np.zeros((n, n), bool)
        edge[0, :] = edge[-1, :] = edge[:, 0] = edge[:, -1] = True
        dirs = c.directions()[:, edge].reshape(-1, 3)
        vals = c.data[:, edge].reshape(-1, 3)
        idx = np.random.default_rng(k).choice(len(dirs), min(16, len(dirs)), replace=False)
        ref = np.array([ggx_reference(env, dirs[i], k / 5) for i in idx])
        np.testing.assert_allclose(vals[idx], ref, rtol=0.02)


def test_cube_to_latlong_is_continuous_across_edges() -> None:
    cube = _smooth().to_cube(16)
    ll = cube_to_latlong(cube, 64).data
    assert np.abs(np.diff(ll, axis=1)).max() < 0.25
    assert np.abs(np.diff(ll, axis=0)).max() < 0.25


def _dfg_quadrature(nv: float, r: float) -> tuple[float, float]:
    alpha = r * r
    k = alpha / 2.0
    v = np.array([math.sqrt(1.0 - nv * nv), 0.0, nv])

    def integrand(phi: float, theta: float, which: int) -> float:
        l = np.array(
            [math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi), math.cos(theta)]
        )
        h = v + l
        h /= np.linalg.norm(h)
        nl, nh, vh = l[2], h[2], float(v @ h)
        d = alpha**2 / (math.pi * (nh * nh * (alpha**2 - 1.0) + 1.0) ** 2)
        g = nv / (nv * (1 - k) + k) * nl / (nl * (1 - k) + k)
        fc = (1.0 - vh) ** 5
        f = d * g / (4.0 * nv) * math.sin(theta)  # brdf * n.l / F, n.l cancels
        return f * ((1.0 - fc) if which == 0 else fc)

    a = dblquad(integrand, 0, math.pi / 2, 0, 2 * math.pi, args=(0,), epsabs=1e-6)[0]
    b = dblquad(integrand, 0, math.pi / 2, 0, 2 * math.pi, args=(1,), epsabs=1e-6)[0]
    return a, b


def test_brdf_lut_matches_quadrature() -> None:
    size = 8
    lut = brdf_lut(size, samples=1024)
    assert lut.shape == (size, size, 2)
    assert np.all(lut >= 0) and np.all(lut.sum(-1) <= 1.0 + 1e-3)
    for i, j in ((2, 4), (6, 5), (5, 7)):
        nv, r = (i + 0.5) / size, (j + 0.5) / size
        a, b = _dfg_quadrature(nv, r)
        np.testing.assert_allclose(lut[j, i], [a, b], rtol=0.02, atol=2e-3)
