"""Spherical harmonics: basis against SciPy, exact projection, rotation, band factors."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.special as sps
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

from envshade.conventions import SH_BAND_FACTORS
from envshade.envmap import CubeMap, LatLongMap
from envshade.light import (
    sh_band_factors,
    sh_basis,
    sh_eval,
    sh_irradiance,
    sh_project,
    sh_rotate,
    sh_window,
)

from ._maps import gauss_map


def _unit(n: int, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def test_basis_matches_scipy_without_condon_shortley() -> None:
    d = _unit(60, 0)
    order = 10
    y = sh_basis(d, order)
    theta = np.arccos(d[:, 2])
    phi = np.arctan2(d[:, 1], d[:, 0])
    for l in range(order + 1):
        for m in range(-l, l + 1):
            c = sps.sph_harm_y(l, abs(m), theta, phi) * (-1.0) ** abs(m)  # remove CS phase
            ref = c.real if m == 0 else math.sqrt(2.0) * (c.real if m > 0 else c.imag)
            np.testing.assert_allclose(y[:, l * (l + 1) + m], ref, atol=1e-12)


def test_band_one_follows_the_three_js_order() -> None:
    d = _unit(10, 1)
    y = sh_basis(d, 1)
    k = math.sqrt(3.0 / (4.0 * math.pi))
    np.testing.assert_allclose(y[:, 1], k * d[:, 1], atol=1e-14)  # Y1,-1 ~ y
    np.testing.assert_allclose(y[:, 2], k * d[:, 2], atol=1e-14)  # Y1,0 ~ z
    np.testing.assert_allclose(y[:, 3], k * d[:, 0], atol=1e-14)  # Y1,1 ~ x


def test_projection_of_each_basis_function_is_one_hot_to_1e6() -> None:
    order = 8
    for k in range(81):
        env = gauss_map(lambda d, k=k: sh_basis(d, order)[..., k])
        c = sh_project(env, order)[:, 0]
        e = np.zeros(81)
        e[k] = 1.0
        np.testing.assert_allclose(c, e, atol=1e-6)


def test_projection_on_a_latlong_is_one_hot_to_its_quadrature_error() -> None:
    d = LatLongMap(np.zeros((256, 512, 1), np.float32)).directions()
    y = sh_basis(d, 4)
    for k in (0, 2, 6, 13, 20, 24):
        c = sh_project(LatLongMap(y[..., k : k + 1].astype(np.float32)), 4)[:, 0]
        e = np.zeros(25)
        e[k] = 1.0
        np.testing.assert_allclose(c, e, atol=2e-4)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rotation_equals_projecting_the_rotated_map(seed: int) -> None:
    order = 8
    rot = Rotation.random(random_state=seed).as_matrix()
    a = np.array([0.3, -0.5, 0.81])
    a /= np.linalg.norm(a)

    def f(d: np.ndarray) -> np.ndarray:
        return np.stack([np.exp(1.5 * (d @ a)), 1.0 + d[..., 0] * d[..., 1] ** 2], -1)

    src = sh_project(gauss_map(f, 40, 80), order)
    rotated = sh_project(gauss_map(lambda d: f(d @ rot), 40, 80), order)  # L(R^T d)
    got = sh_rotate(src, rot)
    assert np.linalg.norm(got - rotated) <= 1e-4 * np.linalg.norm(rotated)
    # Rotation is orthogonal per band: power is kept.
    np.testing.assert_allclose(np.linalg.norm(got, axis=0), np.linalg.norm(src, axis=0))


def test_rotation_composes_and_moves_features_forward() -> None:
    r1 = Rotation.random(random_state=5).as_matrix()
    r2 = Rotation.random(random_state=6).as_matrix()
    c = np.random.default_rng(0).normal(size=(49, 3))
    np.testing.assert_allclose(sh_rotate(sh_rotate(c, r1), r2), sh_rotate(c, r2 @ r1), atol=1e-10)
    np.testing.assert_allclose(sh_rotate(c, np.eye(3)), c, atol=1e-12)
    # A lobe toward +X rotated by 90 degrees about +Y points toward -Z.
    lobe = sh_basis(np.array([1.0, 0.0, 0.0]), 3)
    ry = Rotation.from_euler("y", 90, degrees=True).as_matrix()
    out = sh_rotate(lobe, ry)
    dirs = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    vals = sh_eval(out, dirs)
    assert vals[0] > 0.9 * vals.max() and vals[0] == vals.max()


def test_band_factors_match_conventions_and_funk_hecke() -> None:
    a = sh_band_factors(12)
    np.testing.assert_allclose(a[:3], SH_BAND_FACTORS, rtol=1e-15)
    for l in range(13):
        # Funk-Hecke for the clamped cosine: A_l = 2 pi int_0^1 t P_l(t) dt.
        ref = 2.0 * math.pi * quad(lambda t, l=l: t * sps.eval_legendre(l, t), 0.0, 1.0)[0]
        assert abs(a[l] - ref) < 1e-10, l
    assert np.all(a[3::2] == 0.0)


def test_cube_furnace_has_only_the_dc_coefficient() -> None:
    env = CubeMap(np.full((6, 16, 16, 3), 1.7, np.float32))
    c = sh_project(env, 2)
    np.testing.assert_allclose(c[0], 1.7 * math.sqrt(4.0 * math.pi), rtol=1e-6)
    assert np.abs(c[1:]).max() < 1e-6
    e = sh_irradiance(c, env.directions().reshape(-1, 3))
    np.testing.assert_allclose(e, math.pi * 1.7, rtol=1e-6)


def test_sh_irradiance_of_a_band_limited_map_is_the_exact_convolution() -> None:
    # L = 1 + 0.5 z: E(n) = pi + (2 pi / 3) 0.5 n_z exactly.
    env = gauss_map(lambda d: 1.0 + 0.5 * d[..., 2])
    n = np.random.default_rng(3).normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e = sh_irradiance(sh_project(env, 2), n)[:, 0]
    np.testing.assert_allclose(e, math.pi + math.pi / 3.0 * n[:, 2], rtol=1e-6)


def test_windows() -> None:
    c = np.ones((25, 2))
    np.testing.assert_array_equal(sh_window(c, "none"), c)
    for kind in ("hanning", "lanczos"):
        w = sh_window(c, kind)[:, 0]
        bands = [w[l * l] for l in range(5)]
        assert bands[0] == 1.0 and all(x > y for x, y in zip(bands, bands[1:], strict=False))
        assert bands[-1] > 0.0
    with pytest.raises(ValueError, match="window"):
        sh_window(c, "box")
    env = gauss_map(lambda d: 1.0 + d[..., 0])
    np.testing.assert_allclose(
        sh_project(env, 4, window="hanning"), sh_window(sh_project(env, 4), "hanning")
    )


def test_projection_of_a_sunny_sky_is_the_direct_sum_and_takes_a_window() -> None:
    from envshade.conventions import luminance
    from envshade.envmap import procedural

    env = procedural.sky(sun_elevation=0.6, height=96)
    lum = luminance(env.data)
    assert lum.max() > 1e3 * np.median(lum)
    d = env.directions().reshape(-1, 3)
    w = env.solid_angles().reshape(-1)
    direct = sh_basis(d, 4).T @ (env.data.reshape(-1, 3).astype(np.float64) * w[:, None])
    got = sh_project(env, 4)
    np.testing.assert_allclose(got, direct, rtol=1e-5, atol=1e-6 * np.abs(direct).max())
    for window in ("hanning", "lanczos"):
        np.testing.assert_allclose(sh_project(env, 4, window), sh_window(got, window), rtol=1e-12)
