"""Irradiance maps: white furnace, brute force vs direct integration, fast vs brute force."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest

from envshade.envmap import CubeMap, EnvMap, LatLongMap
from envshade.io import load_env
from envshade.light import (
    direct_irradiance,
    irradiance_at,
    irradiance_error,
    irradiance_map,
    median_cut,
    relative_error,
    shade_lights,
)

from ..conftest import HDRI, shared_panoramas
from ._maps import gauss_map

NAMES = [p.stem for p in shared_panoramas()]


@lru_cache(maxsize=8)
def _env(name: str) -> EnvMap:
    return load_env(HDRI / f"{name}.hdr")


@lru_cache(maxsize=8)
def _brute(name: str) -> CubeMap:
    m = irradiance_map(_env(name), 32, "brute")
    assert isinstance(m, CubeMap)
    return m


@pytest.mark.parametrize("method", ["fast", "sh", "brute"])
def test_white_furnace_every_method_every_texel(method: str) -> None:
    maps = [LatLongMap(np.full((32, 64, 3), 1.7, np.float32))]
    if method != "sh":  # SH on a lat-long carries the midpoint rule's error in L20
        maps.append(CubeMap(np.full((6, 12, 12, 3), 1.7, np.float32)))
    else:
        maps = [CubeMap(np.full((6, 12, 12, 3), 1.7, np.float32))]
    for env in maps:
        for layout in ("cube", "latlong"):
            m = irradiance_map(env, 8, method, layout)
            np.testing.assert_allclose(m.data, 1.7, rtol=2e-6)
            e = irradiance_map(env, 8, method, layout, scale="irradiance")
            np.testing.assert_allclose(e.data, math.pi * 1.7, rtol=2e-6)


def test_brute_force_on_an_exact_quadrature_layout() -> None:
    # L = max(0, z)^0 + z: E(n) = pi + (2 pi/3) n_z for the linear part.
    env = gauss_map(lambda d: 2.0 + d[..., 2], 96, 192)
    n = np.random.default_rng(0).normal(size=(30, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    e = irradiance_at(env, n, "brute")[:, 0]
    np.testing.assert_allclose(e, 2.0 * math.pi + 2.0 * math.pi / 3.0 * n[:, 2], rtol=2e-4)


@pytest.mark.parametrize("name", NAMES)
def test_brute_force_matches_direct_integration(name: str) -> None:
    env = _env(name)
    n = np.random.default_rng(7).normal(size=(6, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    got = irradiance_at(env, n, "brute")
    ref = np.array([direct_irradiance(env, x) for x in n])
    np.testing.assert_allclose(got, ref, rtol=1e-4)
    # ... and the brute map's own texels (cube centres) too.
    b = _brute(name)
    dirs = b.directions().reshape(-1, 3)
    idx = np.random.default_rng(1).choice(len(dirs), 4, replace=False)
    ref = np.array([direct_irradiance(env, dirs[i]) for i in idx]) / math.pi
    np.testing.assert_allclose(b.data.reshape(-1, 3)[idx], ref, rtol=1e-4)


@pytest.mark.parametrize("name", NAMES)
def test_fast_is_within_1_percent_mean_3_percent_max_of_brute_force(name: str) -> None:
    err = irradiance_error(_env(name), "fast", reference=_brute(name))
    assert err["mean"] < 0.01 and err["max"] < 0.03, err


def test_sh_is_not_good_enough_on_the_studio() -> None:
    # The reason `fast` exists: nine coefficients miss the studio's lamps badly.
    err = irradiance_error(_env("studio"), "sh", reference=_brute("studio"))
    assert err["mean"] > 0.1


@pytest.mark.parametrize("name", NAMES)
def test_median_cut_256_lights(name: str) -> None:
    env = _env(name)
    lights = median_cut(env, 256)
    assert len(lights) == 256
    np.testing.assert_allclose(lights.rgb.sum(axis=0), env.power(), rtol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(lights.directions, axis=1), 1.0, rtol=1e-12)
    b = _brute(name)
    shade = shade_lights(b.directions(), 1.0, lights)
    rel = relative_error(shade, b.data)
    assert rel.mean() < 0.02, rel.mean()


def test_median_cut_any_count_and_json() -> None:
    env = LatLongMap(np.random.default_rng(0).random((16, 32, 3)).astype(np.float32))
    for n in (1, 3, 7, 64):
        lights = median_cut(env, n)
        assert len(lights) == n
        np.testing.assert_allclose(lights.rgb.sum(axis=0), env.power(), rtol=1e-9)
    js = median_cut(env, 2).to_json()
    assert len(js["lights"]) == 2 and len(js["lights"][0]["direction"]) == 3
    # One bright texel: one light points at it.
    data = np.zeros((16, 32, 3), np.float32)
    data[3, 20] = 100.0
    spot = LatLongMap(data)
    lights = median_cut(spot, 4)
    d = spot.directions()[3, 20]
    assert np.max(lights.directions @ d) > 0.9999


def test_shade_lights_is_the_lecture_formula() -> None:
    from envshade.light.median_cut import Lights

    lights = Lights(np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]), np.array([[2.0], [4.0]]))
    n = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [math.sqrt(0.5), math.sqrt(0.5), 0.0]])
    got = shade_lights(n, 0.5, lights)[:, 0]
    np.testing.assert_allclose(got, 0.5 / math.pi * np.array([2.0, 0.0, 6.0 * math.sqrt(0.5)]))


def test_bad_arguments() -> None:
    env = LatLongMap(np.ones((8, 16, 3), np.float32))
    with pytest.raises(ValueError, match="method"):
        irradiance_map(env, 4, "magic")
    with pytest.raises(ValueError, match="scale"):
        irradiance_map(env, 4, scale="lux")
    with pytest.raises(ValueError, match="layout"):
        irradiance_map(env, 4, layout="hexagonal")


def test_irradiance_in_other_layouts() -> None:
    env = LatLongMap(np.full((16, 32, 3), 0.5, np.float32))
    for layout in ("mirrorball", "octahedral", "paraboloid"):
        m = irradiance_map(env, 16, "fast", layout)
        assert m.layout == layout
        v = m.valid()
        np.testing.assert_allclose(m.data[v], 0.5, rtol=1e-5)
        assert np.all(m.data[~v] == 0)


@pytest.mark.parametrize("name", ["studio", "sunset"])
def test_fast_on_other_layouts(name: str) -> None:
    # The generic path (any layout): cube and mirror ball made from the panorama.
    env = _env(name)
    for other in (env.to_cube(128), env.convert("mirrorball", 256)):
        err = irradiance_error(other, "fast", size=16)
        assert err["mean"] < 0.01 and err["max"] < 0.03, (other, err)
