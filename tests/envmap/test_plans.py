"""Resampling plans and their cache: a plan is the geometry only, a cache is bounded and may
be owned by the caller, and a plan's product equals direct seamless sampling."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.envmap import PLANS, CubeMap, LatLongMap, MirrorBallMap, PlanCache, convert


def _env(kind: str, seed: int) -> LatLongMap | CubeMap | MirrorBallMap:
    rng = np.random.default_rng(seed)
    if kind == "latlong":
        return LatLongMap(rng.random((32, 64, 3), dtype=np.float32) + 0.1)
    if kind == "cube":
        return CubeMap(rng.random((6, 16, 16, 3), dtype=np.float32) + 0.1)
    return MirrorBallMap(rng.random((40, 40, 3), dtype=np.float32) + 0.1)


CASES = [
    # (source, target, size, rotation, filter): upsampling, downsampling (sub-sampled), masked
    # source and target, nearest, rotated.
    ("latlong", "cube", 64, None, "bilinear"),
    ("latlong", "cube", 8, (0.3, 0.2, 0.1), "bilinear"),
    ("cube", "latlong", 64, None, "bilinear"),
    ("mirrorball", "latlong", 48, (0.5, 0.0, 0.0), "bilinear"),
    ("latlong", "mirrorball", 24, None, "bilinear"),
    ("cube", "octahedral", 32, None, "nearest"),
]


@pytest.mark.parametrize(("src", "dst", "size", "rot", "filt"), CASES)
def test_a_plan_is_the_geometry_only(src: str, dst: str, size: int, rot, filt: str) -> None:
    plans = PlanCache()
    env, other = _env(src, 1), _env(src, 2)
    first = convert(env, dst, size, rotation=rot, filter=filt, plans=plans).data
    assert len(plans) == 1
    again = convert(env, dst, size, rotation=rot, filter=filt, plans=plans).data
    assert len(plans) == 1
    np.testing.assert_array_equal(again, first)
    # Other data of the same shape goes through the same plan as through a fresh one.
    cached = convert(other, dst, size, rotation=rot, filter=filt, plans=plans).data
    direct = convert(other, dst, size, rotation=rot, filter=filt, plans=PlanCache()).data
    np.testing.assert_array_equal(cached, direct)


def test_plan_cache_is_bounded_and_the_callers_own() -> None:
    plans = PlanCache(max_plans=3)
    before = len(PLANS)
    env = _env("latlong", 3)
    for size in range(2, 8):
        convert(env, "cube", size, plans=plans)
    assert len(plans) == 3
    assert len(PLANS) == before  # the package's cache was not touched
    small = PlanCache(max_bytes=1)  # keeps only the last plan, whatever its size
    convert(env, "cube", 4, plans=small)
    convert(env, "cube", 5, plans=small)
    assert len(small) == 1


def test_unantialiased_plan_is_the_sampler_at_texel_centres() -> None:
    # convert(antialias=False) and EnvMap.sample are the one bilinear sampler: the same value
    # at every output texel centre.
    env = _env("cube", 4)
    out = convert(env, "latlong", 20, antialias=False, plans=PlanCache())
    np.testing.assert_allclose(out.data, env.sample(out.directions()), rtol=1e-5, atol=1e-6)
