"""Symmetric resampling plans (lat-long <-> cube without rotation) against the general path."""

from __future__ import annotations

import importlib
import threading

import numpy as np
import pytest

from envshade.envmap import MAP_TYPES, CubeMap, LatLongMap, convert, get_layout
from envshade.envmap import _symmetry as sym

conv = importlib.import_module("envshade.envmap.convert")


def _general(env, layout, size, **kw):  # type: ignore[no-untyped-def]
    """The same conversion through the general (full, unsymmetric) resampler."""
    conv.clear_plan_cache()
    saved = conv._symmetric
    conv._symmetric = lambda *a, **k: False
    try:
        return convert(env, layout, size, **kw)
    finally:
        conv._symmetric = saved
        conv.clear_plan_cache()


def _env(kind: str, n: int, channels: int = 3, seed: int = 0):  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(seed)
    if kind == "latlong":
        h, w = n if isinstance(n, tuple) else (n, 2 * n)
        return LatLongMap(rng.random((h, w, channels), dtype=np.float32) + 0.05)
    return CubeMap(rng.random((6, n, n, channels), dtype=np.float32) + 0.05)


# Outputs of more than 2^17 texels read one trilinear sample per texel (smaller downsampled
# outputs average sub-samples and take the general path).
CASES = [
    # (source, source size, target, target size, keywords, channels)
    ("latlong", 512, "cube", 160, {}, 3),  # downsampling: trilinear over the rip-map
    ("latlong", 512, "cube", 161, {}, 3),  # odd faces: the blocks' images overlap
    ("latlong", (101, 1024), "cube", 160, {}, 3),  # odd source height
    ("latlong", 128, "cube", 100, {}, 1),  # upsampling
    ("latlong", 256, "cube", 128, {"antialias": False}, 4),
    ("cube", 256, "latlong", 258, {}, 3),  # downsampling over the cube's mips (G8: W % 8 = 4)
    ("cube", 256, "latlong", 264, {}, 3),  # W % 8 = 0: all 16 elements
    ("cube", 48, "latlong", 152, {}, 4),  # upsampling, 16 elements
    ("cube", 48, "latlong", 150, {}, 3),
    ("cube", 64, "cube", 160, {}, 3),
]


@pytest.mark.parametrize(("src", "n", "dst", "size", "kw", "ch"), CASES)
def test_symmetric_plan_matches_general_resampler(src, n, dst, size, kw, ch) -> None:  # type: ignore[no-untyped-def]
    env = _env(src, n, ch)
    conv.clear_plan_cache()
    fast = convert(env, dst, size, **kw)
    key = next(iter(conv._plans))
    assert isinstance(conv._plans[key], sym.SymPlan)
    slow = _general(env, dst, size, **kw)
    a, b = np.asarray(fast.data), np.asarray(slow.data)
    assert a.shape == b.shape and np.isfinite(a).all()
    rel = np.abs(a - b) / np.abs(b)
    # Equal to float32 rounding, but for texels where a rounding of the level choice
    # (or, for cube targets, the polar u-level cap) differs: at most a handful.
    assert np.mean(rel > 1e-3) < 2e-4
    assert rel.mean() < 1e-5


# Probe layouts share the two mirrors (x -> -x, y -> -y) with lat-long maps. Probe outputs
# take one sample per texel from about 410 texels up (smaller ones average sub-samples).
PROBE_CASES = [
    ("latlong", "mirrorball", 416),
    ("latlong", "spheremap", 417),  # odd: the quadrants share the middle row and column
    ("latlong", "angular", 416),
    ("latlong", "octahedral", 384),
    ("mirrorball", "latlong", 300),
    ("angular", "latlong", 300),
    ("octahedral", "latlong", 301),  # odd height: its rows are shared by the two halves
    ("latlong-odd", "mirrorball", 416),  # a 255 x 510 source: no quarter turn, the mirrors
    ("cube", "latlong", 301),  # the cube's mirrors, into an odd-height lat-long map
    ("mirrorball", "cube", 200),  # the mirrors on a cube: halves of +X, +Y, quadrants of +-Z
    ("angular", "cube", 161),  # odd faces
]


@pytest.mark.parametrize(("src", "dst", "size"), PROBE_CASES)
def test_probe_plans_match_general_resampler(src: str, dst: str, size: int) -> None:
    rng = np.random.default_rng(3)
    if src.startswith("latlong"):
        h = 255 if src == "latlong-odd" else 256
        env = LatLongMap(rng.random((h, 2 * h, 3), dtype=np.float32) + 0.05)
    elif src == "cube":
        env = CubeMap(rng.random((6, 128, 128, 3), dtype=np.float32) + 0.05)
    else:
        env = MAP_TYPES[src](rng.random((256, 256, 3), dtype=np.float32) + 0.05)
    conv.clear_plan_cache()
    fast = convert(env, dst, size)
    assert any(isinstance(p, sym.SymPlan) for p in conv._plans.values())
    slow = _general(env, dst, size)
    a, b = np.asarray(fast.data), np.asarray(slow.data)
    assert a.shape == b.shape and np.isfinite(a).all()
    assert np.array_equal(a == 0, b == 0)  # outside a probe's disc: zero in both
    rel = np.abs(a - b) / np.maximum(np.abs(b), 1e-6)
    # Equal to float32 rounding, but for the few texels around -Z read from a mirror ball
    # (whose whole rim is that one direction, so rounding moves their taps along it).
    assert rel.max() < 1e-2 and np.count_nonzero(rel.max(axis=-1) > 1e-3) <= 8
    assert rel.mean() < 1e-5
    np.testing.assert_allclose(fast.power(), slow.power(), rtol=1e-4)  # (float32 sums)


@pytest.mark.parametrize("name", sym.PROBES)
def test_probe_action_is_the_mirror(name: str) -> None:
    """The flips of :func:`probe_action` are the mirrors on the texels holding data."""
    geo = get_layout(name)
    n = 9
    shape = (1, n, n)
    jj, ii = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(n), indexing="ij"))
    d, ok = geo.texel_to_dir(np.zeros_like(jj), ii + 0.5, jj + 0.5, shape)
    grid, ok = d.reshape(n, n, 3), np.asarray(ok, bool).reshape(n, n)
    for gi in sym.MIRRORS:
        img = np.zeros((1, n, n, 3))
        sym.face_view(img, sym.probe_action(sym.GROUP[gi])[0])[...] = (
            grid @ sym.group_matrix(*sym.GROUP[gi]).T
        )
        np.testing.assert_allclose(img[0][ok], grid[ok], atol=1e-12)


def test_polar_texels_stay_close() -> None:
    """The u-level cap (a quarter turn must stay a column shift) only touches the texels at
    the very centre of the +-Y faces, and only by a few percent."""
    env = _env("latlong", 512)
    fast = np.asarray(convert(env, "cube", 160).data)
    slow = np.asarray(_general(env, "cube", 160).data)
    rel = np.abs(fast - slow) / slow
    bad = np.argwhere(rel.max(axis=-1) > 1e-3)
    assert len(bad) <= 16
    assert set(bad[:, 0].tolist()) <= {2, 3}
    assert (np.abs(bad[:, 1:] - 79.5) < 3).all()
    assert rel.max() < 0.15


def test_nearest_matches_up_to_ties() -> None:
    env = _env("latlong", 128)
    fast = np.asarray(convert(env, "cube", 96, filter="nearest").data)
    slow = np.asarray(_general(env, "cube", 96, filter="nearest").data)
    src = np.asarray(env.data).reshape(-1, 3)
    # Every texel is a source texel (a tie may pick the neighbour), and almost all agree.
    flat = fast.reshape(-1, 3)
    assert np.isin(flat[:, 0], src[:, 0]).all()
    assert np.mean(np.any(fast != slow, axis=-1)) < 0.01


@pytest.mark.parametrize("n", [4, 5, 7])
def test_cube_action_is_the_rotation(n: int) -> None:
    """The face maps found on a 4 x 4 cube hold for every size: g d(t) = d(g t)."""
    geo = get_layout("cube")
    shape = (6, n, n)
    pp, jj, ii = (a.ravel() for a in np.meshgrid(*map(np.arange, shape), indexing="ij"))
    d, _ = geo.texel_to_dir(pp, ii + 0.5, jj + 0.5, shape)
    for e in sym.GROUP:
        g = sym.group_matrix(*e)
        maps = sym.cube_action(e)
        img = np.zeros(shape + (3,))
        for p in range(6):
            view = sym.face_view(img, maps[p])
            view[...] = d[pp == p].reshape(n, n, 3) @ g.T
        np.testing.assert_allclose(img.reshape(-1, 3), d, atol=1e-12)


def test_action_tables_are_the_derived_ones() -> None:
    assert len(set(sym.GROUP)) == 16
    for e in sym.GROUP:
        assert sym.latlong_action(e) == sym.derive_latlong_action(e)
        assert sym.cube_action(e) == sym.derive_cube_action(e)


@pytest.mark.parametrize(("h", "w"), [(4, 8), (6, 12), (5, 20)])
def test_latlong_action_is_the_rotation(h: int, w: int) -> None:
    geo = get_layout("latlong")
    shape = (1, h, w)
    jj, ii = (a.ravel() for a in np.meshgrid(np.arange(h), np.arange(w), indexing="ij"))
    d, _ = geo.texel_to_dir(np.zeros_like(jj), ii + 0.5, jj + 0.5, shape)
    grid = d.reshape(h, w, 3)
    for e in sym.GROUP:
        flip, q, rev = sym.latlong_action(e)
        moved = grid @ sym.group_matrix(*e).T
        j2 = (h - 1 - np.arange(h)) if flip else np.arange(h)
        i1 = (w - 1 - np.arange(w)) if rev else np.arange(w)
        i2 = (i1 + q * w // 4) % w
        np.testing.assert_allclose(grid[j2][:, i2], moved, atol=1e-12)


@pytest.mark.parametrize(
    ("src", "dst", "size"),
    [("latlong", "cube", 33), ("cube", "latlong", 42), ("cube", "latlong", 44)],
)
def test_every_output_texel_written(src: str, dst: str, size: int) -> None:
    """White furnace (odd faces too): a constant map stays that constant everywhere."""
    n = 16
    if src == "latlong":
        env = LatLongMap(np.full((n, 2 * n, 3), 2.5, np.float32))
    else:
        env = CubeMap(np.full((6, n, n, 3), 2.5, np.float32))
    conv.clear_plan_cache()
    out = np.asarray(convert(env, dst, size).data)
    assert isinstance(next(iter(conv._plans.values())), sym.SymPlan)
    np.testing.assert_allclose(out, 2.5, rtol=1e-5)


def test_threads_share_a_plan() -> None:
    """Concurrent conversions through one cached plan (one borrows its scratch arrays, the
    others get fresh ones) all give the same result."""
    env = _env("latlong", 128)
    conv.clear_plan_cache()
    ref = np.asarray(convert(env, "cube", 64).data)
    results: list[np.ndarray] = []

    def work() -> None:
        for _ in range(3):
            results.append(np.asarray(convert(env, "cube", 64).data))

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(results) == 12
    for r in results:
        np.testing.assert_array_equal(r, ref)
