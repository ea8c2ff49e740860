"""Frames at the driver's floor: what persists between frames, and back-face culling.

A turntable of N frames reuses every upload (mesh buffers, environment textures, targets,
programs, resolved parameters), so it costs N frames, not N set-ups. Closed meshes
(watertight, consistently oriented, outward) are drawn with back faces culled, which must
not change a pixel; open or inside-out meshes stay two-sided.
"""

from __future__ import annotations

import numpy as np

from envshade.geom import Mesh, uv_sphere
from envshade.render import orbit_camera
from envshade.render.gl import Renderer
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA


@requires_gl
def test_orbit_reuses_every_upload(pot, env_smooth) -> None:  # type: ignore[no-untyped-def]
    r = Renderer((64, 48), msaa=4)
    try:
        params = {"edges": 1}
        r.render(pot, env_smooth, CAMERA, shader="toon", params=params)
        mesh_gpu = r.cache.meshes[pot]
        state = (mesh_gpu.vbo, mesh_gpu.ibo, r.cache.env_texture(env_smooth), r.fbo)
        n_targets, n_resolved = len(r.targets), len(r._resolved)
        frames = []
        for k in range(6):
            cam = orbit_camera(np.radians(60.0 * k), np.radians(15.0), 6.5, (0.0, 1.45, 0.0))
            frames.append(r.render(pot, env_smooth, cam, shader="toon", params=params))
        assert r.cache.meshes[pot] is mesh_gpu and len(r.cache.meshes) == 1
        now = (mesh_gpu.vbo, mesh_gpu.ibo, r.cache.env_texture(env_smooth), r.fbo)
        assert all(a is b for a, b in zip(state, now, strict=True))
        assert len(r.targets) == n_targets and len(r._resolved) == n_resolved
        assert np.abs(frames[0] - frames[1]).max() > 0.1  # the camera did move
    finally:
        r.release()


@requires_gl
def test_culling_closed_meshes_changes_no_pixel(env_smooth) -> None:  # type: ignore[no-untyped-def]
    sphere = uv_sphere(1.0, 32, 64)
    inside_out = Mesh(sphere.vertices, sphere.triangles()[:, ::-1])
    cam = orbit_camera(0.4, 0.3, 4.0)
    r = Renderer((96, 72), msaa=4)
    try:
        culled = r.render(sphere, env_smooth, cam, shader="glass")
        assert r.cache.meshes[sphere].closed
        r.cache.meshes[sphere].closed = False  # the same mesh drawn two-sided
        two_sided = r.render(sphere, env_smooth, cam, shader="glass")
        flipped = r.render(inside_out, env_smooth, cam, shader="glass")
        assert not r.cache.meshes[inside_out].closed  # inside-out: never culled
    finally:
        r.release()
    np.testing.assert_array_equal(culled, two_sided)
    np.testing.assert_allclose(flipped, two_sided, atol=2e-3)


@requires_gl
def test_open_mesh_shows_its_inside(env_smooth) -> None:  # type: ignore[no-untyped-def]
    """A hemisphere seen from its open side: the inner faces are drawn (two-sided)."""
    sphere = uv_sphere(1.0, 32, 64)
    v, t = sphere.vertices, sphere.triangles()
    keep = v[t].mean(1)[:, 2] < 0.0  # the far half from a camera on +Z
    cup = Mesh(v, t[keep])
    r = Renderer((64, 64), msaa=0)
    try:
        img = r.render(cup, env_smooth, orbit_camera(0.0, 0.0, 4.0), "diffuse", background="none")
        assert not r.cache.meshes[cup].closed
    finally:
        r.release()
    assert img[32, 32, 3] == 1.0  # the centre pixel sees the cup's inside
