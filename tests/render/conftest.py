"""Fixtures for the GL tests: small renderers, a smooth analytic environment, the teapot."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.envmap import CubeMap, cube_texel_directions
from envshade.geom import teapot
from envshade.render import orbit_camera

#: The teapot seen from the demo's three-quarter view, a bit closer.
CAMERA = orbit_camera(np.radians(25.0), np.radians(18.0), 6.5, target=(0.0, 1.45, 0.0))


def smooth_env(dirs: np.ndarray) -> np.ndarray:
    """A smooth analytic radiance field, quadratic in the direction: (..., 3) -> (..., 3)."""
    d = np.asarray(dirs, np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    r = 0.6 + 0.3 * x + 0.2 * y * y - 0.1 * z
    g = 0.5 + 0.25 * y + 0.15 * x * z
    b = 0.4 - 0.2 * z + 0.2 * x * y
    return np.stack([r, g, b], -1)


def bake(fn, size: int = 64) -> CubeMap:  # type: ignore[no-untyped-def]
    """A cube map of an analytic function sampled at its texel centres."""
    return CubeMap(fn(cube_texel_directions(size)).astype(np.float32))


@pytest.fixture(scope="session")
def pot():  # type: ignore[no-untyped-def]
    return teapot(8)


@pytest.fixture(scope="session")
def env_smooth() -> CubeMap:
    return bake(smooth_env)
