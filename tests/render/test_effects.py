"""Toon bands and outlines, dynamic cube maps, the cube-face views, the Python API."""

from __future__ import annotations

import numpy as np
import pytest

import envshade
from envshade.conventions import CUBE_MAJOR_AXIS, CUBE_MAJOR_SIGN
from envshade.envmap import CubeMap, cube_direction
from envshade.geom import uv_sphere
from envshade.render import Scene, get_renderer, orbit_camera, transform_matrix
from envshade.render.gl import Renderer, cube_face_view, toon_ramps
from envshade.render.params import resolve_params
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA

SIZE = (128, 96)


@pytest.fixture(scope="module")
def flat_renderer():  # type: ignore[no-untyped-def]
    r = Renderer(SIZE, msaa=0)
    yield r
    r.release()


@requires_gl
def test_toon_three_band_ramp_gives_three_diffuse_colours(flat_renderer, pot, env_smooth) -> None:  # type: ignore[no-untyped-def]
    bands = "#3050a0,#70a0d0,#e0f0ff"
    params = {"diffuse_ramp": bands, "outline": 0, "edges": 0, "light": "0.3,0.8,0.5"}
    img = flat_renderer.render(
        pot, env_smooth, CAMERA, shader="toon", params=params, background=False
    )
    gb = flat_renderer.gbuffer(pot, CAMERA)
    p = resolve_params("toon", params)
    ramps = toon_ramps(p)
    d, s, e = ramps["diffuse_ramp"], ramps["specular_ramp"], ramps["edge_ramp"]
    allowed = {
        tuple(np.round(ev * (dv + sv), 5))
        for dv in d
        for sv in np.unique(s, axis=0)
        for ev in np.unique(e, axis=0)
    }
    got = {tuple(c) for c in np.round(img[gb.covered], 5)}
    assert got <= allowed
    # With the edge term 1 and no highlight, exactly the three diffuse colours appear.
    plain = {tuple(np.round(dv, 5)) for dv in d}
    assert len(plain & got) == 3
    params2 = dict(params, specular_ramp="#000000", edge_ramp="#ffffff")
    img2 = flat_renderer.render(
        pot, env_smooth, CAMERA, shader="toon", params=params2, background=False
    )
    colours = np.unique(np.round(img2[gb.covered], 5), axis=0)
    assert len(colours) == 3
    assert {tuple(c) for c in colours} == plain


@requires_gl
def test_outlines_trace_the_silhouette(flat_renderer, pot, env_smooth) -> None:  # type: ignore[no-untyped-def]
    params = {"outline": 3, "outline_color": "green", "edges": 0}
    img = flat_renderer.render(
        pot, env_smooth, CAMERA, shader="toon", params=params, background=(0.0, 0.0, 1.0)
    )
    gb = flat_renderer.gbuffer(pot, CAMERA)
    cov = gb.covered
    # Background pixels touching the object (4-neighbours): the silhouette's outer ring.
    ring = np.zeros_like(cov)
    ring[1:] |= cov[:-1]
    ring[:-1] |= cov[1:]
    ring[:, 1:] |= cov[:, :-1]
    ring[:, :-1] |= cov[:, 1:]
    ring &= ~cov
    green = (img[..., 1] > 0.9) & (img[..., 0] < 0.1) & (img[..., 2] < 0.1)
    assert ring.sum() > 100
    assert green[ring].mean() > 0.95
    # The outline is a thin band: far from the object the background stays blue.
    assert green.sum() < 0.25 * cov.sum()
    no_outline = flat_renderer.render(
        pot,
        env_smooth,
        CAMERA,
        shader="toon",
        params={"outline": 0, "edges": 0},
        background=(0.0, 0.0, 1.0),
    )
    g2 = (no_outline[..., 1] > 0.9) & (no_outline[..., 0] < 0.1)
    assert not g2.any()


@requires_gl
def test_cube_face_views_reproduce_the_cube_layout() -> None:
    """Each face view sends its texel-centre directions to the matching pixel centres."""
    from envshade.render.camera import perspective

    n = 8
    proj = perspective(np.pi / 2, 1.0, 0.1, 10.0)
    c = (np.arange(n) + 0.5) / n
    t, s = np.meshgrid(c, c, indexing="ij")
    for f in range(6):
        d = cube_direction(np.full(s.shape, f), s, t)
        m = proj @ cube_face_view((0.0, 0.0, 0.0), f)
        clip = np.concatenate([d, np.ones(d.shape[:-1] + (1,))], -1) @ m.T
        ndc = clip[..., :2] / clip[..., 3:]
        np.testing.assert_allclose((ndc[..., 0] + 1) / 2, s, atol=1e-12)
        np.testing.assert_allclose((ndc[..., 1] + 1) / 2, t, atol=1e-12)  # row 0 = bottom
        assert clip[..., 3].min() > 0  # in front of the eye
        # A proper rotation: front faces keep their counter-clockwise winding.
        assert np.linalg.det(cube_face_view((0.0, 0.0, 0.0), f)[:3, :3]) > 0
        ax = CUBE_MAJOR_AXIS[f]
        assert np.all(np.sign(d[..., ax]) == CUBE_MAJOR_SIGN[f])


@requires_gl
def test_dynamic_cube_map_reflects_a_neighbouring_sphere(pot) -> None:  # type: ignore[no-untyped-def]
    grey = CubeMap(np.full((6, 16, 16, 3), 0.3, np.float32))
    scene = Scene(env=grey)
    tp = scene.add(pot, "mirror", {"dynamic": 1, "cube_size": 64})
    # A flat red toon sphere; drawn with the wrong facing in the cube passes its normals
    # would point away from the eye and the edge ramp (n.v < 0.2) would make it nearly black.
    toon_red = {"diffuse_ramp": "red", "specular_ramp": "black", "outline": 0, "edges": 0}
    scene.add(uv_sphere(1.0, 24, 48), "toon", toon_red, transform_matrix((3.4, 1.4, 0.5)))
    r = Renderer(SIZE, msaa=0)
    try:
        cam = orbit_camera(np.radians(-20), np.radians(10), 9.0, target=(1.5, 1.4, 0.0))
        gb = r.gbuffer(scene, cam)
        on_pot = gb.object == 0
        img = r.render(scene, grey, cam)
        red = (img[..., 0] > 0.5) & (img[..., 1] < 0.05)
        assert (red & on_pot).sum() > 30, "the sphere does not appear in the reflection"
        tp.material.params["dynamic"] = 0
        img_static = r.render(scene, grey, cam)
        red_static = (img_static[..., 0] > 0.5) & (img_static[..., 1] < 0.05)
        assert (red_static & on_pot).sum() == 0
    finally:
        r.release()


@requires_gl
def test_render_api_returns_float_image_and_reuses_uploads(pot) -> None:  # type: ignore[no-untyped-def]
    a = envshade.render(pot, shader="sh", size=(64, 48), camera=(30, 10), msaa=0)
    assert a.dtype == np.float32 and a.shape == (48, 64, 3) and a.flags.writeable
    assert a._repr_png_().startswith(b"\x89PNG")
    r = get_renderer((64, 48), 0)
    n_mesh = len(r.cache.meshes)
    b = envshade.render(pot, shader="sh", size=(64, 48), camera=(30, 10), msaa=0)
    assert len(r.cache.meshes) == n_mesh
    np.testing.assert_array_equal(a, b)
    with pytest.raises(envshade.EnvshadeError, match="unknown shader"):
        envshade.render(pot, shader="nope", size=(64, 48))
    with pytest.raises(envshade.EnvshadeError, match="unknown parameter"):
        envshade.render(pot, shader="toon", size=(64, 48), params={"bogus": 1})


@requires_gl
@pytest.mark.parametrize("shader", ["mirror", "glass", "diffuse", "sh", "lights"])
def test_white_furnace(shader, pot) -> None:  # type: ignore[no-untyped-def]
    """Under a constant environment L = 1 a white Lambertian surface, a perfect mirror and a
    clear glass all return 1 (the irradiance inputs come from envshade.light). 256 median-cut
    lights only approximate the cosine lobe: within 6 % per pixel, 1 % on average."""
    one = CubeMap(np.ones((6, 16, 16, 3), np.float32))
    r = Renderer((64, 48), msaa=0)
    try:
        p: dict = {"albedo": (1.0, 1.0, 1.0)} if shader in ("diffuse", "sh", "lights") else {}
        if shader == "lights":
            p["lights"] = 256
        img = r.render(pot, one, CAMERA, shader=shader, params=p, background=False)
        gb = r.gbuffer(pot, CAMERA)
        if shader == "lights":
            np.testing.assert_allclose(img[gb.covered], 1.0, atol=0.06)
            assert abs(img[gb.covered].mean() - 1.0) < 0.01
        else:
            np.testing.assert_allclose(img[gb.covered], 1.0, atol=2e-3)
    finally:
        r.release()


@requires_gl
def test_diffuse_shader_matches_brute_force_irradiance() -> None:
    """GL diffuse (irradiance cube from envshade.light) vs direct integration, per normal."""
    from envshade.io import load_env
    from envshade.light import direct_irradiance

    env = load_env()
    sphere = uv_sphere(1.0, 32, 64)
    r = Renderer((96, 96), msaa=0)
    try:
        cam = orbit_camera(0.3, 0.2, 4.0)
        img = r.render(
            sphere, env, cam, shader="diffuse", params={"albedo": (1, 1, 1)}, background=False
        )
        gb = r.gbuffer(sphere, cam)
        ys, xs = np.nonzero(gb.covered)
        pick = np.linspace(0, len(ys) - 1, 12).astype(int)
        for j, i in zip(ys[pick], xs[pick], strict=True):
            e = direct_irradiance(env, gb.normal[j, i].astype(np.float64))[:3] / np.pi
            rel = np.abs(img[j, i] - e) / e
            # 'fast' irradiance (< 1 %) plus bilinear interpolation of the 32^2 cube.
            assert rel.max() < 0.04, (gb.normal[j, i], img[j, i], e)
    finally:
        r.release()


@requires_gl
def test_offline_toon_matches_gl_and_supersamples(pot, env_smooth) -> None:  # type: ignore[no-untyped-def]
    from envshade.render.offline import render_toon_offline

    params = {
        "outline": 0,
        "edges": 0,
        "light": "0.3,0.8,0.5",
        "ramp_filter": "linear",
        "diffuse_ramp": "0:#202050,1:#ffd0a0",
    }
    scene = Scene(env=env_smooth)
    scene.add(pot, "toon", params)
    r = Renderer(SIZE, msaa=0)
    try:
        gl = r.render(scene, env_smooth, CAMERA, background=False)
        gb = r.gbuffer(scene, CAMERA)
    finally:
        r.release()
    cpu = render_toon_offline(scene, env_smooth, CAMERA, SIZE, supersample=1, background=False)
    assert np.abs(cpu[gb.covered] - gl[gb.covered]).max() < 2e-3
    scene.objects[0].material.params.update(outline=2, outline_color="green")
    big = render_toon_offline(scene, env_smooth, CAMERA, SIZE, supersample=3, background=False)
    assert big.shape == (SIZE[1], SIZE[0], 3)
    green = (big[..., 1] > 0.5) & (big[..., 0] < 0.2)
    assert green.sum() > 100 and not green[_eroded(gb.covered, 3)].any()
    with pytest.raises(envshade.EnvshadeError, match="toon"):
        render_toon_offline(Scene([scene.objects[0].__class__(pot)]), env_smooth, CAMERA, SIZE)


def _eroded(mask: np.ndarray, k: int) -> np.ndarray:
    out = mask.copy()
    for _ in range(k):
        m = out.copy()
        m[1:] &= out[:-1]
        m[:-1] &= out[1:]
        m[:, 1:] &= out[:, :-1]
        m[:, :-1] &= out[:, 1:]
        out = m
    return out


def test_envshade_render_is_a_plain_function() -> None:
    """envshade.render is a function, whatever was imported first; the package's names
    still import (from envshade.render import ...)."""
    import subprocess
    import sys

    code = (
        "from envshade.render import orbit_camera, Scene\n"
        "import envshade, envshade.render.gl, types\n"
        "assert isinstance(envshade.render, types.FunctionType), type(envshade.render)\n"
        "from envshade.render import SHADERS\n"
        "assert 'bubble' in SHADERS\n"
        "print('ok')\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "ok", out.stderr
