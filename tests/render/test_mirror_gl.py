"""The real driver as an oracle: a mirror sphere reflects the right directions."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.envmap import CubeMap, cube_texel_directions
from envshade.geom import uv_sphere
from envshade.render import Camera, perspective
from tests.conftest import requires_gl

pytestmark = requires_gl


def direction_env(n: int = 64) -> CubeMap:
    """Radiance that encodes its own direction: L(d) = 0.5 + 0.5 d (smooth, so filtering is exact
    to first order)."""
    return CubeMap((0.5 + 0.5 * cube_texel_directions(n)).astype(np.float32))


@pytest.fixture(scope="module")
def renderer():  # type: ignore[no-untyped-def]
    from envshade.render.gl import Renderer

    r = Renderer((256, 256), msaa=0)
    yield r
    r.release()


def project(cam: Camera, p: np.ndarray, size: int) -> tuple[int, int]:
    clip = perspective(cam.fov_y, 1.0, cam.near, cam.far) @ cam.view() @ np.append(p, 1.0)
    ndc = clip[:2] / clip[3]
    col = (ndc[0] + 1) / 2 * size
    row = (1 - ndc[1]) / 2 * size
    return int(row), int(col)


def test_mirror_sphere_centre_and_rim(renderer) -> None:  # type: ignore[no-untyped-def]
    env = direction_env()
    cam = Camera(eye=(0.0, 0.0, 4.0), fov_y=np.radians(35.0))
    img = renderer.render(uv_sphere(1.0, 128, 256), env, cam, background=False)
    size = img.shape[0]
    # Centre pixel: the normal faces the camera, so it shows the direction back at it (+Z).
    c = img[size // 2 - 1 : size // 2 + 1, size // 2 - 1 : size // 2 + 1].mean((0, 1))
    assert np.allclose(c, 0.5 + 0.5 * np.array([0.0, 0.0, 1.0]), atol=0.01)
    # Near the rim (surface point at 70 degrees from +Z): the reflection points behind.
    for ang in (np.radians(70.0), np.radians(-65.0)):
        p = np.array([np.sin(ang), 0.0, np.cos(ang)])
        view = p - np.array(cam.eye)
        view /= np.linalg.norm(view)
        r = view - 2 * np.dot(view, p) * p
        assert r[2] < -0.5
        row, col = project(cam, p, size)
        assert np.allclose(img[row, col], 0.5 + 0.5 * r, atol=0.03), (img[row, col], r)


def test_skybox_shows_the_environment_around_the_camera(renderer) -> None:  # type: ignore[no-untyped-def]
    env = direction_env()
    cam = Camera(eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fov_y=np.radians(90.0))
    img = renderer.render(None, env, cam, background=True)
    n = img.shape[0]
    assert np.allclose(img[n // 2, n // 2], [0.5, 0.5, 0.0], atol=0.01)  # looking at -Z
    right = 0.5 + 0.5 * np.array([1.0, 0.0, -1.0]) / np.sqrt(2)
    assert np.allclose(img[n // 2, n - 1], right, atol=0.02)  # right edge: 45 deg toward +X
    top = 0.5 + 0.5 * np.array([0.0, 1.0, -1.0]) / np.sqrt(2)
    assert np.allclose(img[0, n // 2], top, atol=0.02)  # row 0 is up


def test_float_framebuffer_keeps_hdr_values(renderer) -> None:  # type: ignore[no-untyped-def]
    env = CubeMap(np.full((6, 8, 8, 3), 1000.0, np.float32))
    cam = Camera(eye=(0.0, 0.0, 4.0))
    img = renderer.render(uv_sphere(1.0, 16, 32), env, cam, background=True)
    assert np.allclose(img, 1000.0, rtol=1e-5)
