"""The ``sh`` shader never returns negative radiance, on the GPU and in its NumPy twin.

Nine SH coefficients cannot hold a sun or a bright lamp: the truncated irradiance rings below
zero on the far side (on studio.hdr for 1.6 % of all directions). Irradiance is never
negative, so both the GLSL program and ``shade.lambert_sh`` clamp it at 0.
"""

from __future__ import annotations

import numpy as np
import pytest

from envshade import shade
from envshade.envmap import cube_texel_directions
from envshade.geom import uv_sphere
from envshade.io import load_env
from envshade.render import ibl
from envshade.render.gl import Renderer
from tests.conftest import HDRI, requires_gl
from tests.render.conftest import CAMERA

ALBEDO = (0.8, 0.8, 0.8)


def _raw(normals: np.ndarray, sh: np.ndarray) -> np.ndarray:
    """The unclamped order-2 sum (the formula before the clamp), for the oracle."""
    return np.asarray(ALBEDO) / np.pi * (shade.sh9_basis(normals) @ sh)


@pytest.mark.parametrize("name", ["sunset", "studio"])
def test_twin_is_the_clamped_sum(name: str) -> None:
    sh = ibl.sh9_irradiance(load_env(HDRI / f"{name}.hdr"))
    d = cube_texel_directions(32).reshape(-1, 3)
    got = shade.lambert_sh(d, sh, ALBEDO)
    raw = _raw(d, sh)
    assert got.min() >= 0.0
    np.testing.assert_allclose(got, np.maximum(raw, 0.0), rtol=0, atol=1e-12)
    if name == "studio":  # the hard case: the plain sum does go negative there
        assert (raw < 0).any(-1).mean() > 0.005


@requires_gl
@pytest.mark.parametrize("name", ["sunset", "studio"])
def test_gl_sh_never_negative(name: str) -> None:
    env = load_env(HDRI / f"{name}.hdr")
    sh = ibl.sh9_irradiance(env)
    sphere = uv_sphere(1.3, 48, 96)  # every normal direction, seen from the test camera
    target = np.eye(4)
    target[:3, 3] = (0.0, 1.45, 0.0)
    r = Renderer((160, 120), msaa=0)
    try:
        img = r.render(sphere, env, CAMERA, shader="sh", model=target, background=False)
        gb = r.gbuffer(sphere, CAMERA, target)
    finally:
        r.release()
    assert img.min() >= 0.0, f"{int((img < 0).any(-1).sum())} negative pixels"
    cov = gb.covered
    n = gb.normal[cov].astype(np.float64)
    want = shade.lambert_sh(n, sh, ALBEDO)
    assert np.abs(img[cov] - want).max() < 2e-3
    if name == "studio":
        assert (_raw(n, sh) < 0).any(-1).sum() > 20  # pixels the clamp changed
