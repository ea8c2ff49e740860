"""Procedural environments: white furnace, directional light, Preetham sky, studio."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envshade.envmap import procedural


def test_constant_is_the_white_furnace() -> None:
    env = procedural.constant([0.5, 1.0, 2.0], height=16)
    assert np.allclose(env.power(), 4 * np.pi * np.array([0.5, 1.0, 2.0]))
    assert np.ptp(env.data[..., 1]) == 0


@pytest.mark.parametrize("spread", [0.0, 0.02, 0.3])
def test_directional_power_and_direction(spread: float) -> None:
    d = np.array([0.3, -0.5, 0.81])
    d /= np.linalg.norm(d)
    env = procedural.directional(d, [2.0, 1.0, 0.5], spread, height=64)
    assert np.allclose(env.power(), [2.0, 1.0, 0.5], rtol=1e-6)
    k = np.unravel_index(np.argmax(env.data[..., 0]), env.data.shape[:2])
    assert np.degrees(np.arccos(env.directions()[k] @ d)) < 2.5


def test_sky_sun_ground_and_colour() -> None:
    elev = math.radians(35)
    env = procedural.sky(elev, 2.5, height=64)
    d = env.directions()
    lum = env.data @ np.array([0.2126, 0.7152, 0.0722])
    k = np.unravel_index(np.argmax(lum), lum.shape)
    sun = procedural.sun_direction(elev)
    assert np.degrees(np.arccos(np.clip(d[k] @ sun, -1, 1))) < 3
    ground = env.data[d[..., 1] < 0]
    assert np.ptp(ground, axis=0).max() < 1e-5  # uniform Lambertian ground
    up = d[..., 1] > 0.95
    assert (env.data[up][:, 2] > env.data[up][:, 0]).all()  # the zenith is blue
    # Preetham zenith luminance (kcd/m^2) for T = 2.5 at this sun: formula of the paper
    t, th = 2.5, math.pi / 2 - elev
    chi = (4 / 9 - t / 120) * (math.pi - 2 * th)
    yz = (4.0453 * t - 4.9710) * math.tan(chi) - 0.2155 * t + 2.4192
    assert np.isclose(np.median(lum[0]), yz, rtol=0.03)
    # Sun power: the sun outshines the whole sky dome for a clear sky
    no_sun = procedural.sky(elev, 2.5, height=64, sun=False)
    assert env.power()[0] > 2 * no_sun.power()[0]


def test_sky_turbidity_makes_the_horizon_whiter() -> None:
    clear = procedural.sky(math.radians(40), 2.0, height=32, sun=False)
    hazy = procedural.sky(math.radians(40), 8.0, height=32, sun=False)
    row = 14  # just above the horizon
    r_clear = clear.data[row, :, 2].mean() / clear.data[row, :, 0].mean()
    r_hazy = hazy.data[row, :, 2].mean() / hazy.data[row, :, 0].mean()
    assert r_hazy < r_clear
    with pytest.raises(ValueError, match="turbidity"):
        procedural.sky(0.3, 0.5)


def test_studio_has_soft_boxes_on_a_dark_gradient() -> None:
    env = procedural.studio(height=64)
    lum = env.data.mean(-1)
    assert lum.max() > 10 and np.percentile(lum, 20) < 0.15
    assert (env.data >= 0).all() and np.isfinite(env.data).all()
