"""Conversion between layouts: power, white furnace, masking, rotation, panorama round trips."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from envshade.envmap import (
    ALL_LAYOUTS,
    LAYOUTS,
    CubeMap,
    LatLongMap,
    MirrorBallMap,
    convert,
    rotation_matrix,
)
from envshade.io import read_image
from tests.conftest import shared_panoramas


@functools.cache
def studio_small() -> LatLongMap:
    """A real HDR panorama (studio, peak ~3500) box-reduced to 128 x 256 for speed."""
    img = read_image(shared_panoramas()[3])  # studio.hdr
    env = LatLongMap(img)
    return env.mips()[2]


def smooth_env(h: int = 64) -> LatLongMap:
    env = LatLongMap(np.zeros((h, 2 * h, 3), np.float32))
    d = env.directions()
    spot = np.exp((d @ np.array([0.6, 0.64, -0.48]) - 1) / 0.02)
    data = 1 + 0.5 * d[..., :1] + 0.3 * d[..., 1:2] ** 2 + 40 * spot[..., None] * [1, 0.8, 0.6]
    return LatLongMap(data.astype(np.float32))


TARGETS = [(lay, s) for lay in ALL_LAYOUTS if lay != "faces" for s in (16, 48)]


@pytest.mark.parametrize(("layout", "size"), TARGETS)
def test_power_preserved_every_conversion(layout: str, size: int) -> None:
    src = studio_small()
    p0 = src.power()
    out = convert(src, layout, size)
    assert np.allclose(out.power(), p0, rtol=5e-3), out.power() / p0 - 1
    # and back again to lat-long at a different size
    back = convert(out, "latlong", 40)
    assert np.allclose(back.power(), p0, rtol=5e-3), back.power() / p0 - 1


@pytest.mark.parametrize("layout", [n for n in LAYOUTS])
def test_white_furnace_stays_constant(layout: str) -> None:
    env = LatLongMap(np.full((32, 64, 3), 0.7, np.float32))
    out = convert(env, layout, 24)
    v = out.data[out.valid()]
    assert np.allclose(v, 0.7, rtol=1e-5)
    assert np.allclose(out.power(), 0.7 * 4 * np.pi, rtol=1e-3)
    assert (out.data[~out.valid()] == 0).all()


def test_downsampling_does_not_alias() -> None:
    # A checkerboard finer than the target texels must average to its mean, not beat.
    env = LatLongMap(np.zeros((256, 512, 1), np.float32))
    jj, ii = np.indices((256, 512))
    env = LatLongMap((((jj + ii) % 2) * 2.0).astype(np.float32)[..., None])
    for layout, size in (("cube", 24), ("latlong", 32), ("octahedral", 40)):
        out = convert(env, layout, size)
        v = out.data[out.valid()]
        assert abs(v.mean() - 1) < 0.01 and v.std() < 0.05, (layout, v.std())


def test_mips_keep_power() -> None:
    src = studio_small()
    for m in src.mips():
        assert np.allclose(m.power(), src.power(), rtol=1e-5)
    cube = convert(src, "cube", 32)
    levels = cube.mips()
    assert [lv.size for lv in levels] == [32, 16, 8, 4, 2, 1]
    for m in levels:
        assert isinstance(m, CubeMap) and np.allclose(m.power(), cube.power(), rtol=1e-5)


def test_probe_outside_disc_is_masked_not_smeared() -> None:
    env = smooth_env()
    ball = convert(env, "mirrorball", 64)
    assert isinstance(ball, MirrorBallMap)
    assert (ball.data[~ball.valid()] == 0).all()
    dirty = np.where(ball.valid()[..., None], ball.data, 1e6).astype(np.float32)
    back_clean = convert(ball, "latlong", 32)
    back_dirty = convert(MirrorBallMap(dirty), "latlong", 32)
    assert np.array_equal(back_clean.data, back_dirty.data)
    assert back_dirty.data.max() < 100


def test_rotation_moves_the_spot_and_inverts() -> None:
    env = smooth_env(96)
    r = rotation_matrix(np.radians(70), np.radians(-25), np.radians(10))
    rot = convert(env, "latlong", 96, rotation=r)
    lum = rot.data.sum(-1)
    k = np.unravel_index(np.argmax(lum), lum.shape)
    spot = r @ (np.array([0.6, 0.64, -0.48]))
    assert np.degrees(np.arccos(np.clip(rot.directions()[k] @ spot, -1, 1))) < 2.5
    assert np.allclose(rot.power(), env.power(), rtol=2e-3)
    back = convert(rot, "latlong", 96, rotation=r.T)
    err = np.abs(back.data - env.data).sum() / np.abs(env.data).sum()
    assert err < 0.01
    # yaw, pitch, roll in radians are accepted too
    rot2 = convert(env, "latlong", 96, rotation=(np.radians(70), np.radians(-25), np.radians(10)))
    assert np.allclose(rot2.data, rot.data)


def test_yaw_quarter_turn_is_a_column_shift() -> None:
    # Yaw by +90 degrees about +Y carries +Z (u = 0) to +X (u = 0.75): columns move by -W/4.
    env = smooth_env(32)
    rot = convert(env, "latlong", 32, rotation=rotation_matrix(np.pi / 2), filter="nearest")
    assert np.allclose(rot.data, np.roll(env.data, -16, axis=1))


def test_nearest_and_unknown_layout() -> None:
    env = smooth_env(16)
    out = convert(env, "cube", 8, filter="nearest")
    assert out.data.shape == (6, 8, 8, 3)
    with pytest.raises(ValueError, match="unknown layout"):
        convert(env, "cylinder", 8)


@pytest.mark.parametrize("path", shared_panoramas(), ids=lambda p: p.stem)
def test_panorama_round_trip_latlong_cube_latlong(path) -> None:
    # Equal resolution: a cube with as many texels as the 1024 x 512 panorama (6 N^2 = 2 H^2).
    img = read_image(path)
    env = LatLongMap(img)
    cube = convert(env, "cube", 296)
    back = convert(cube, "latlong", img.shape[0])
    # Radiance is kept: mean relative error of the mean radiance per channel (texel mean and
    # solid-angle mean) under 1 %.
    rel_mean = np.abs(back.data.mean(axis=(0, 1)) / img.mean(axis=(0, 1)) - 1)
    assert rel_mean.max() < 0.01, rel_mean
    assert np.allclose(back.power(), env.power(), rtol=5e-3)
    assert np.allclose(cube.power(), env.power(), rtol=5e-3)
    # Per texel, the round trip (two resamplings) is no worse than one bilinear fetch halfway
    # between texels of the panorama itself; a flipped face or a misplaced seam would be far
    # worse than that.
    half = 0.25 * (
        img + np.roll(img, 1, 1) + np.roll(img, 1, 0) + np.roll(np.roll(img, 1, 0), 1, 1)
    )
    err = np.abs(back.data - img).sum() / np.abs(img).sum()
    ref = np.abs(half[1:] - img[1:]).sum() / np.abs(img[1:]).sum()
    assert err < ref, (err, ref)


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_maps_display_themselves_in_jupyter(layout: str) -> None:
    env = convert(smooth_env(16), layout, 8)
    png = env._repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    h, w = env.preview().shape[:2]
    assert int.from_bytes(png[16:20], "big") == w and int.from_bytes(png[20:24], "big") == h


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_conversion_puts_radiance_at_the_right_directions(layout: str) -> None:
    # A smooth analytic environment converted to any layout has, at every texel, the value of
    # the function at that texel's direction (a flipped or turned layout would not).
    def f(d: np.ndarray) -> np.ndarray:
        return np.stack([1.5 + d[..., 0], 1.5 + d[..., 1], 1.5 + d[..., 2]], axis=-1)

    src = LatLongMap(np.zeros((96, 192, 3), np.float32))
    src = LatLongMap(f(src.directions()).astype(np.float32))
    out = convert(src, layout, 32)
    ok = out.valid()
    if LAYOUTS[layout].masked:
        # A probe's rim texels average over a wide wedge around -Z (the map is singular
        # there), so compare the texels at least three texels inside the rim.
        from scipy.ndimage import binary_erosion

        ok = binary_erosion(ok, iterations=3)
    err = np.abs(out.data[ok] - f(out.directions()[ok]))
    assert err.max() < 0.06 and err.mean() < 0.01, (err.max(), err.mean())
