"""Accuracy on maps with a sun: the shared sunset.hdr and a procedural sky (Preetham).

Every check here has a smooth-map twin in test_convert.py / test_sampling.py / test_plans.py;
a sun (10^3 x the median radiance and more, in a few texels) is where aliasing, lost power,
a misplaced tap or a wrong symmetric image shows."""

from __future__ import annotations

import functools
import math

import numpy as np
import py360convert
import pytest

from envshade.conventions import luminance
from envshade.envmap import (
    CubeMap,
    LatLongMap,
    PlanCache,
    convert,
    get_layout,
    mip_chain,
    procedural,
    symmetry,
)
from envshade.io import read_image
from tests.conftest import HDRI


@functools.cache
def sunset() -> LatLongMap:
    """sunset.hdr (1024 x 512, its sun 4 10^3 x the median) box-reduced to 512 x 256 (10^3 x)."""
    return LatLongMap(read_image(HDRI / "sunset.hdr")).mips()[1]


@functools.cache
def sky() -> LatLongMap:
    return procedural.sky(math.radians(20.0), 3.0, 128, sun_azimuth=0.6)


def _general(env, layout: str, size: int):  # type: ignore[no-untyped-def]
    """The same conversion without the symmetric reduction (a full plan)."""
    saved = symmetry.symmetric_stencil
    symmetry.symmetric_stencil = lambda key: None  # type: ignore[assignment]
    try:
        return convert(env, layout, size, plans=PlanCache())
    finally:
        symmetry.symmetric_stencil = saved  # type: ignore[assignment]


def test_the_maps_have_a_sun() -> None:
    for env in (sunset(), sky()):
        lum = luminance(env.data)
        assert lum.max() > 1e3 * np.median(lum), lum.max() / np.median(lum)


@pytest.mark.parametrize("layout", ["cube", "latlong", "mirrorball", "octahedral", "paraboloid"])
@pytest.mark.parametrize("which", ["sunset", "sky"])
def test_power_kept_under_a_sun(which: str, layout: str) -> None:
    env = sunset() if which == "sunset" else sky()
    out = convert(env, layout, 64)
    np.testing.assert_allclose(out.power(), env.power(), rtol=2e-3)
    back = convert(out, "latlong", 48)
    np.testing.assert_allclose(back.power(), env.power(), rtol=2e-3)


def test_the_sun_stays_where_it_is() -> None:
    # The brightest spot of every layout's copy of the sky points at the sun.
    s = procedural.sun_direction(math.radians(20.0), 0.6)
    for layout in ("cube", "latlong", "mirrorball", "angular", "octahedral", "paraboloid"):
        d = convert(sky(), layout, 96).brightest_direction()
        assert math.degrees(math.acos(min(1.0, float(d @ s)))) < 1.5, layout


@pytest.mark.parametrize(
    ("source", "layout", "size"),
    [("latlong", "cube", 160), ("cube", "latlong", 264), ("latlong", "octahedral", 400),
     ("mirrorball", "latlong", 300), ("cube", "cube", 200)],
)  # fmt: skip
def test_symmetric_plans_equal_full_plans_under_a_sun(source: str, layout: str, size: int) -> None:
    env = sunset() if source == "latlong" else convert(sunset(), source, 128)
    plans = PlanCache()
    fast = convert(env, layout, size, plans=plans)
    plan = next(iter(plans._plans.values()))
    assert plan.images is not None  # (the reduction applied)
    full = _general(env, layout, size)
    rel = np.abs(fast.data - full.data) / np.abs(full.data).max()
    # The u-levels of a lat-long source stop at widths of 4 texels under turns: the few texels
    # nearest the poles may differ; nowhere else beyond float rounding.
    assert (rel > 1e-5).sum() <= 16 and rel.max() < 2e-3, ((rel > 1e-5).sum(), rel.max())
    np.testing.assert_allclose(fast.power(), env.power(), rtol=2e-3)


@pytest.mark.parametrize("shape", [(3, 6), (5, 10), (6, 12), (12, 24)])
def test_half_turns_only_cap_the_u_levels(shape: tuple[int, int]) -> None:
    # Widths of 2 mod 4 admit the half turn but not the quarter turns: the u-levels a
    # symmetric plan reads stop where the half turn still permutes columns (a 3 x 6 source
    # into lat-long 61 once failed an assertion).
    rng = np.random.default_rng(sum(shape))
    data = rng.random(shape + (3,)).astype(np.float32)
    data[shape[0] // 3, shape[1] // 5] = 4e3  # (a sun)
    env = LatLongMap(data)
    for layout, size in (("latlong", 61), ("cube", 40), ("latlong", 3)):
        fast, full = convert(env, layout, size, plans=PlanCache()), _general(env, layout, size)
        rel = np.abs(fast.data - full.data) / np.abs(full.data).max()
        assert rel.max() < 2e-3, (layout, size, rel.max())
        np.testing.assert_allclose(fast.power(), env.power(), rtol=2e-3)


def test_widths_with_few_halvings_keep_the_polar_filtering() -> None:
    # 300 columns halve twice: under quarter turns the u-levels would stop at level 0, and the
    # texels far from the equator would be filtered too little in u; the plan then uses the
    # mirrors alone, and every texel matches the full plan's (under the old rule: up to 23 % off).
    env = convert(sunset(), "latlong", 150)
    plans = PlanCache()
    fast = convert(env, "cube", 128, plans=plans)
    assert next(iter(plans._plans.values())).images is not None  # (still a reduced plan)
    full = _general(env, "cube", 128)
    own = np.abs(fast.data - full.data).max(axis=-1) / np.abs(full.data).max(axis=-1)
    assert own.max() < 1e-3, own.max()


@pytest.mark.parametrize(("seed", "block"), [(0, None), (1, None), (2, None), (3, None), (4, 37),
                                             (5, 37)])  # fmt: skip
def test_symmetric_plans_equal_full_plans_fuzzed(
    seed: int, block: int | None, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Random shapes of the layouts with symmetries, a sun in each, into random targets (disc
    # probes into odd cubes aside: -Z is their whole rim, a singular direction). With ``block``
    # the representatives come in blocks of 37, each with columns and border fills of its own.
    if block is not None:
        monkeypatch.setattr(symmetry, "_BLOCK_ROWS", block)
    rng = np.random.default_rng(seed)
    for _ in range(6):
        h = int(rng.integers(1, 40))
        data = rng.random((h, 2 * h, 3)).astype(np.float32)
        data[rng.integers(0, h), rng.integers(0, 2 * h)] = 1e3
        env = LatLongMap(data)
        source = str(rng.choice(["latlong", "cube", "octahedral"]))
        if source != "latlong":
            env = convert(env, source, int(rng.integers(1, 40)), plans=PlanCache())
        layout = str(rng.choice(["cube", "latlong", "mirrorball", "octahedral", "paraboloid"]))
        size = int(rng.integers(1, 70))
        fast, full = convert(env, layout, size, plans=PlanCache()), _general(env, layout, size)
        rel = np.abs(fast.data - full.data).max() / np.abs(full.data).max()
        assert rel < 1e-4, (source, env.data.shape, layout, size, rel)


def test_sampling_a_sun_at_texel_centres_returns_the_texels() -> None:
    for layout in ("cube", "latlong", "spheremap", "octahedral"):
        env = convert(sunset(), layout, 64)
        ok = env.valid()
        d = env.directions()[ok]
        np.testing.assert_allclose(env.sample(d), env.data[ok], rtol=1e-4, atol=1e-4)


def test_mip_chain_keeps_the_suns_power() -> None:
    env = convert(sunset(), "cube", 64)
    geo = get_layout("cube")
    levels = mip_chain(geo, env.plane_shape, env.data)
    assert [lv.shape[1] for lv in levels] == [64, 32, 16, 8, 4, 2, 1]
    for lv in levels:
        np.testing.assert_allclose(CubeMap(lv).power(), env.power(), rtol=1e-5)


def test_unantialiased_cube_agrees_with_py360convert_under_a_sun() -> None:
    # Both are bilinear lookups at the face texel centres (py360convert's faces are ours
    # mirrored: see test_peer_py360convert.py); they agree within a few % per texel (the
    # peer's lookup differs by a fraction of a texel), and the sun is on the same face.
    img = sunset().data
    peer = py360convert.e2c(img, 64, mode="bilinear", cube_format="dict")
    ours = convert(sunset(), "cube", 64, antialias=False).data
    lum_peer, lum_ours = [], []
    for key, face, flip in (("F", 5, 1), ("R", 0, 1), ("B", 4, 1), ("L", 1, 1), ("U", 2, 0),
                            ("D", 3, 0)):  # fmt: skip
        mine = ours[face][:, ::-1] if flip else ours[face][::-1, :]
        rel = np.abs(mine - peer[key]) / (np.abs(peer[key]) + 1e-3)
        assert np.median(rel) < 0.05, (key, np.median(rel))
        lum_peer.append(luminance(peer[key]).max())
        lum_ours.append(luminance(mine).max())
    assert int(np.argmax(lum_peer)) == int(np.argmax(lum_ours))
