"""Cached resampling plans: repeated conversions give the first call's result."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from envshade.envmap import CubeMap, LatLongMap, MirrorBallMap, convert

# The module (the package's ``convert`` attribute is the function).
conv = importlib.import_module("envshade.envmap.convert")


def _env(kind: str, seed: int) -> LatLongMap | CubeMap | MirrorBallMap:
    rng = np.random.default_rng(seed)
    if kind == "latlong":
        return LatLongMap(rng.random((32, 64, 3), dtype=np.float32) + 0.1)
    if kind == "cube":
        return CubeMap(rng.random((6, 16, 16, 3), dtype=np.float32) + 0.1)
    return MirrorBallMap(rng.random((40, 40, 3), dtype=np.float32) + 0.1)


CASES = [
    # (source, target, size, rotation, filter): upsampling (one read per texel, chunked
    # first call), downsampling (sub-sampled), masked source and target, nearest, rotated.
    ("latlong", "cube", 64, None, "bilinear"),
    ("latlong", "cube", 8, (0.3, 0.2, 0.1), "bilinear"),
    ("cube", "latlong", 64, None, "bilinear"),
    ("mirrorball", "latlong", 48, (0.5, 0.0, 0.0), "bilinear"),
    ("latlong", "mirrorball", 24, None, "bilinear"),
    ("cube", "octahedral", 32, None, "nearest"),
]


@pytest.mark.parametrize(("src", "dst", "size", "rot", "filt"), CASES)
def test_cached_plan_matches_first_call(src: str, dst: str, size: int, rot, filt: str) -> None:
    conv.clear_plan_cache()
    env, other = _env(src, 1), _env(src, 2)
    first = convert(env, dst, size, rotation=rot, filter=filt).data
    # The first conversion keeps no plan, unless it is a symmetric one (no rotation, one
    # sample per texel, layouts sharing symmetries: see envshade.envmap._symmetry). Here: the
    # upsampling lat-long <-> cube cases and cube -> octahedral (the two mirrors).
    symmetric = rot is None and (
        {src, dst} <= {"latlong", "cube"} or (src, dst) == ("cube", "octahedral")
    )
    assert len(conv._plans) == (1 if symmetric else 0)
    second = convert(env, dst, size, rotation=rot, filter=filt).data
    assert len(conv._plans) == 1
    third = convert(env, dst, size, rotation=rot, filter=filt).data
    np.testing.assert_allclose(second, first, rtol=2e-6, atol=1e-7)
    np.testing.assert_array_equal(third, second)
    # The plan is the geometry only: other data of the same shape goes through it unchanged.
    cached = convert(other, dst, size, rotation=rot, filter=filt).data
    conv.clear_plan_cache()
    direct = convert(other, dst, size, rotation=rot, filter=filt).data
    np.testing.assert_allclose(cached, direct, rtol=2e-6, atol=1e-7)


def test_plan_cache_is_bounded() -> None:
    conv.clear_plan_cache()
    env = _env("latlong", 3)
    for size in range(2, 4 + conv._PLAN_CACHE_SIZE):
        convert(env, "cube", size)
        convert(env, "cube", size)
    assert len(conv._plans) == conv._PLAN_CACHE_SIZE
