"""Prefiltered specular mips against brute force on smooth and sunny maps; the BRDF table."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.integrate import dblquad

from envshade.conventions import luminance
from envshade.envmap import (
    CubeMap,
    EnvMap,
    LatLongMap,
    cube_lookup,
    cube_texel_directions,
    procedural,
)
from envshade.io import load_env
from envshade.light import brdf_lut, cube_to_latlong, ggx_reference, prefilter_specular, specular
from envshade.light.cellsum import CellPyramid, lobe_sums
from envshade.light.lobes import lobe_kernel, lobe_norm, lobe_reference, lobe_width
from envshade.light.specular import mip_sizes

from ..conftest import HDRI
from ._maps import downsample, gauss_map


def _smooth() -> LatLongMap:
    d = LatLongMap(np.zeros((96, 192, 3), np.float32)).directions()
    a = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])
    f = 1.5 + d[..., 0] + 0.8 * np.exp(8.0 * (d @ a - 1.0))
    return LatLongMap((f[..., None] * np.array([1.0, 0.7, 0.4])).astype(np.float32))


@lru_cache(maxsize=4)
def _map(name: str) -> LatLongMap:
    """Accuracy maps: smooth, the sunset and studio panoramas (256 x 128), a sky with a sun
    (384 x 192)."""
    if name == "smooth":
        return _smooth()
    if name == "sky":
        env = procedural.sky(sun_elevation=0.6, height=192)
    else:
        env = downsample(load_env(HDRI / f"{name}.hdr"), 4)
    assert isinstance(env, LatLongMap)
    return env


def test_small_maps_are_as_hard_as_full_size() -> None:
    # The prefilter sums the 16384 most powerful texels one by one for its wide lobes: on the
    # 256 x 128 studio that would be every lamp texel. The 4x smaller maps are only as hard
    # as the full-size ones if the lamps there overflow it too, as they do at full size.
    # The tests below scale the one-by-one count with the texel count (1024 here).
    def overflow(env: EnvMap, points: int) -> float:
        lum = luminance(env.data)
        return float(np.count_nonzero(lum > 8 * np.median(lum))) / points

    full = overflow(load_env(HDRI / "studio.hdr"), specular._POINTS)
    assert full > 10  # 208,832 lamp texels above 8 x the median at 1024 x 512
    assert overflow(_map("studio"), 1024) >= 0.9 * full


def _sun_ratio(env: EnvMap) -> float:
    lum = luminance(env.data)
    return float(lum.max() / np.median(lum))


def _errors(env: EnvMap, out: EnvMap, model: str, k: int, mips: int) -> tuple[float, float]:
    """Mean and max relative luminance error of every texel of ``out`` against brute force."""
    ref = lobe_reference(env, out.directions(), model, k, mips)
    rel = np.abs(luminance(out.data) - luminance(ref)) / luminance(ref)
    return float(rel.mean()), float(rel.max())


@pytest.mark.parametrize("layout", ["cube", "latlong"])
@pytest.mark.parametrize("model", ["ggx", "phong", "blinn"])
def test_white_furnace_every_mip(model: str, layout: str) -> None:
    env = LatLongMap(np.full((16, 32, 3), 2.5, np.float32))
    mips = prefilter_specular(env, 16, 5, model, layout=layout)
    assert [m.size for m in mips if isinstance(m, CubeMap)] in ([], [16, 8, 4, 2, 1])
    assert [m.data.shape[0] for m in mips] == ([6] * 5 if layout == "cube" else [32, 16, 8, 4, 2])
    for m in mips:
        np.testing.assert_allclose(m.data, 2.5, rtol=1e-5)


def test_reference_white_furnace_and_exact_quadrature() -> None:
    # A constant map gives the constant; on a Gauss-Legendre layout (exact for polynomials)
    # L = 2 + z gives 2 + lambda_1 n_z with lambda_1 = 2 pi int K(c) c dc / Z (Funk-Hecke).
    const = LatLongMap(np.full((32, 64, 3), 0.7, np.float32))
    n = np.random.default_rng(0).normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    np.testing.assert_allclose(ggx_reference(const, n, 0.6), 0.7, rtol=1e-5)
    env = gauss_map(lambda d: 2.0 + d[..., 2], 256, 512)
    for k in (4, 6, 8):
        c = np.linspace(0.0, 1.0, 200001)
        moment = np.trapezoid(lobe_kernel("ggx", k, 9, c) * c, c)
        lam = 2 * math.pi * moment / lobe_norm("ggx", k, 9)
        got = lobe_reference(env, n, "ggx", k, 9)[:, 0]
        np.testing.assert_allclose(got, 2.0 + lam * n[:, 2], rtol=2e-3)


def test_reference_converges_with_a_finer_quadrature_of_the_same_map() -> None:
    # The same piecewise-constant map, each texel split 4 x 4: the brute force is the sum over
    # texel centres, so its value must not move by more than 1 % where the lobe spans texels.
    env = _map("sunset")
    fine = LatLongMap(np.repeat(np.repeat(env.data, 4, axis=0), 4, axis=1))
    n = CubeMap(np.zeros((6, 4, 4, 1), np.float32)).directions().reshape(-1, 3)
    for k in (2, 4, 8):
        a = luminance(lobe_reference(env, n, "ggx", k, 8))
        b = luminance(lobe_reference(fine, n, "ggx", k, 8))
        np.testing.assert_allclose(a, b, rtol=0.01, err_msg=f"mip {k}")


def test_roughness_zero_mip_is_the_source_texel() -> None:
    env = _map("sky")
    mip0 = prefilter_specular(env, 16, 3)[0]
    d = mip0.directions().reshape(-1, 3)
    np.testing.assert_array_equal(mip0.data.reshape(-1, 3), env.sample(d, "nearest"))
    np.testing.assert_array_equal(mip0.data, ggx_reference(env, mip0.directions(), 0.0))


def test_maps_are_sunny() -> None:
    assert _sun_ratio(_map("sky")) >= 1e4
    assert _sun_ratio(_map("sunset")) > 500  # 3.8e3 at full size


@pytest.fixture
def quarter_points(monkeypatch: pytest.MonkeyPatch) -> None:
    """The one-by-one texels scaled with the map (16384 at 1024 x 512, 1024 at 256 x 128), so
    that the small maps' lamps overflow them as the full-size ones' do."""
    monkeypatch.setattr(specular, "_POINTS", 1024)


@pytest.mark.usefixtures("quarter_points")
@pytest.mark.parametrize("name", ["smooth", "sky", "sunset", "studio"])
def test_ggx_every_texel_matches_brute_force(name: str) -> None:
    env = _map(name)
    mips = prefilter_specular(env, 32, 6)
    for k in range(1, 4):  # faces 16, 8, 4
        mean, worst = _errors(env, mips[k], "ggx", k, 6)
        assert mean <= 0.01 and worst <= 0.05, (name, k, mean, worst)


@pytest.mark.usefixtures("quarter_points")
@pytest.mark.parametrize("name", ["smooth", "sky", "sunset", "studio"])
def test_latlong_mips_at_their_own_texel_centres(name: str) -> None:
    env = _map(name)
    mips = prefilter_specular(env, 16, 5, layout="latlong")
    assert mips[1].data.shape == (16, 32, 3)
    for k in range(1, 3):  # 16 and 8 rows
        mean, worst = _errors(env, mips[k], "ggx", k, 5)
        assert mean <= 0.01 and worst <= 0.05, (name, k, mean, worst)


@pytest.mark.usefixtures("quarter_points")
@pytest.mark.parametrize("model", ["phong", "blinn"])
@pytest.mark.parametrize("name", ["smooth", "sky", "sunset", "studio"])
def test_phong_and_blinn_every_texel_matches_brute_force(model: str, name: str) -> None:
    env = _map(name)
    mips = prefilter_specular(env, 16, 6, model)
    for k in (1, 2, 3):
        mean, worst = _errors(env, mips[k], model, k, 6)
        assert mean <= 0.01 and worst <= 0.05, (name, model, k, mean, worst)


@pytest.mark.parametrize("model", ["ggx", "phong"])
def test_threads_give_the_one_thread_sums(model: str) -> None:
    # lobe_sums shares the output tiles among threads (every threads-th tile to each): a tile's
    # cells, one-by-one texels and sums are its own, so any thread count gives the same bits.
    env = _map("sunset")
    points = specular._Points(env)
    pyramid = CellPyramid(env, 64).without(points.index)
    nrm = cube_texel_directions(16).reshape(-1, 3).astype(np.float64)
    width = lobe_width(model, 2, 6)
    one_by_one = (points.dirs, points.weights)
    args = (pyramid, nrm, model, 2, 6, width, 2.5, 0.5, 0.3, one_by_one)
    one = lobe_sums(*args, threads=1)
    assert np.isfinite(one).all() and (one[:, -1] > 0).all()
    for threads in (2, 3, 7):  # 216 tiles of 0.3 rad: shares of 31 or 30 tiles for 7
        np.testing.assert_array_equal(lobe_sums(*args, threads=threads), one)


def test_no_seams_at_face_edges() -> None:
    env = _smooth()
    for model in ("ggx", "phong"):
        for cube in prefilter_specular(env, 32, 6, model)[1:5]:
            assert isinstance(cube, CubeMap)
            n = cube.size
            dirs = cube.directions()
            jumps, steps = [], []
            for f in range(6):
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


def test_mip_sizes_and_cube_to_latlong_is_continuous() -> None:
    assert mip_sizes(16, 5) == [16, 8, 4, 2, 1]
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
