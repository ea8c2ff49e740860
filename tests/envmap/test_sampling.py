"""Seamless sampling: continuity across cube edges and corners, lat-long wrap and poles."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from envshade.envmap import LAYOUTS, CubeMap, LatLongMap, convert


def _edges() -> list[tuple[np.ndarray, np.ndarray]]:
    # The 12 cube edges as (midpoint direction, direction along the edge).
    out = []
    for a, b in itertools.combinations(range(3), 2):
        for sa, sb in itertools.product((-1, 1), repeat=2):
            m = np.zeros(3)
            m[a], m[b] = sa, sb
            along = np.zeros(3)
            along[3 - a - b] = 1.0
            out.append((m, along))
    return out


def _path_across(m: np.ndarray, along: np.ndarray, offset: float, steps: int) -> np.ndarray:
    # A path that crosses the edge at its point m + offset * along, perpendicular to it.
    p = m + offset * along
    across = np.cross(p, along)
    across /= np.linalg.norm(across)
    t = np.linspace(-0.2, 0.2, steps)[:, None]
    d = p / np.linalg.norm(p) + t * across
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("n", [4, 9])
def test_cube_bilinear_is_continuous_across_every_edge(n: int) -> None:
    rng = np.random.default_rng(n)
    cube = CubeMap(rng.random((6, n, n, 3)).astype(np.float32))
    steps = 4001
    for m, along in _edges():
        for offset in (0.0, 0.37, -0.81, 0.999):  # 0.999: next to a corner
            d = _path_across(m, along, offset, steps)
            v = cube.sample(d)
            jumps = np.abs(np.diff(v, axis=0)).max(axis=1)
            # the path moves about 0.4 rad in `steps`; a texel is ~2/n rad: per step the value
            # may change by at most the largest texel difference times (step / texel) (x2 for
            # the stretching of texels near edges)
            step = 0.4 / steps
            bound = 1.0 * (step / (2.0 / n)) * 2.0 * 2.0
            assert jumps.max() < bound, (m, offset, jumps.max(), bound)


def test_clamped_edges_would_fail_the_continuity_check() -> None:
    # The same check on per-face clamped filtering (no seams handled) finds the jump.
    n = 4
    rng = np.random.default_rng(4)
    data = rng.random((6, n, n, 1)).astype(np.float32)
    m, along = _edges()[0]
    d = _path_across(m, along, 0.3, 4001)
    from envshade.envmap import cube_lookup

    f, s, t = cube_lookup(d)
    x = np.clip(s * n - 0.5, 0, n - 1)
    y = np.clip(t * n - 0.5, 0, n - 1)
    x0, y0 = np.minimum(x.astype(int), n - 2), np.minimum(y.astype(int), n - 2)
    fx, fy = x - x0, y - y0
    v = (
        data[f, y0, x0, 0] * (1 - fx) * (1 - fy)
        + data[f, y0, x0 + 1, 0] * fx * (1 - fy)
        + data[f, y0 + 1, x0, 0] * (1 - fx) * fy
        + data[f, y0 + 1, x0 + 1, 0] * fx * fy
    )
    assert np.abs(np.diff(v)).max() > 0.01


def test_cube_corner_reads_mean_of_three_texels() -> None:
    n = 4
    data = np.zeros((6, n, n, 1), np.float32)
    data[0, 0, n - 1] = 3.0  # +X face texel at its corner toward +Y, -Z
    data[2, 0, n - 1] = 6.0  # +Y face texel at the same corner
    data[5, 0, 0] = 9.0  # -Z face texel at the same corner
    v = CubeMap(data).sample(np.array([1.0, 1.0, -1.0]) / np.sqrt(3))
    assert np.isclose(v[0], 6.0, rtol=1e-5)


def test_latlong_wraps_and_is_continuous_over_the_poles() -> None:
    rng = np.random.default_rng(5)
    env = LatLongMap(rng.random((8, 16, 3)).astype(np.float32))
    # across the u = 0 seam (direction +Z)
    phi = np.linspace(-0.3, 0.3, 3001)
    d = np.stack([np.sin(phi), np.zeros_like(phi), np.cos(phi)], axis=1)
    assert np.abs(np.diff(env.sample(d), axis=0)).max() < 0.02
    # over the north pole along a meridian
    th = np.linspace(-0.5, 0.5, 3001)
    d = np.stack([np.sin(th), np.cos(th), np.zeros_like(th)], axis=1)
    assert np.abs(np.diff(env.sample(d), axis=0)).max() < 0.02


@pytest.mark.parametrize("name", list(LAYOUTS))
def test_every_layout_samples_its_own_texels(name: str) -> None:
    # Sampling any map at its texel centres returns the texels (nearest and bilinear).
    geo = LAYOUTS[name]
    base = LatLongMap(np.random.default_rng(6).random((16, 32, 3)).astype(np.float32))
    env = convert(base, name, 12)
    d = env.directions()[env.valid()]
    assert np.allclose(env.sample(d, "nearest"), env.data[env.valid()])
    assert np.allclose(env.sample(d, "bilinear"), env.data[env.valid()], atol=1e-5)
    assert geo.name == env.layout
