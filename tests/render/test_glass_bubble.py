"""Glass (total internal reflection, two interfaces) and the soap bubble, GPU against twin.

Each GLSL program is compared with its NumPy twin (``Shader.twin``) on the float G-buffer's
interior pixels; the bubble's thin-film formula is checked against an explicit sum of the
film's multiple reflections, and under a constant environment it returns exactly 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envshade.envmap import CubeMap
from envshade.errors import EnvshadeError
from envshade.geom import uv_sphere
from envshade.render import get_shader, resolve_params
from envshade.render.gl import Renderer
from envshade.render.scene import transform_matrix
from envshade.render.shaders import REGISTRY, Shader, TwinInputs
from envshade.shade import film_reflectance, reflect, refract
from tests.cli.test_render_cli import run_here
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA, smooth_env
from tests.render.test_twins import _interior

SIZE = (128, 96)
MODEL = transform_matrix((0.2, -0.1, 0.0), (5.0, -20.0, 3.0), (1.1, 0.95, 1.0))
ROT = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # yaw 90 degrees


@pytest.fixture(scope="module")
def rig(env_smooth, pot):  # type: ignore[no-untyped-def]
    r = Renderer(SIZE, msaa=0, env_mipmaps=False)
    gb = r.gbuffer(pot, CAMERA, MODEL, backfaces=True)
    yield r, gb
    r.release()


def _inputs(gb, mask, time: float = 0.0) -> TwinInputs:  # type: ignore[no-untyped-def]
    return TwinInputs(
        gb.position[mask].astype(np.float64),
        gb.normal[mask].astype(np.float64),
        gb.view[mask].astype(np.float64),
        env=smooth_env,
        rotation=ROT.T,  # world -> environment frame of a map turned by ROT
        intensity=1.7,
        back_position=gb.back_position,
        back_normal=gb.back_normal,
        back_covered=gb.back_covered,
        pixels=gb.pixels(mask),
        view_proj=gb.view_proj,
        time=time,
    )


def _compare(rig, env, pot, shader, params, time=0.0):  # type: ignore[no-untyped-def]
    r, gb = rig
    img = r.render(
        pot,
        env,
        CAMERA,
        shader=shader,
        model=MODEL,
        background=False,
        params=params,
        env_rotation=ROT,
        env_intensity=1.7,
        time=time,
    )
    mask = _interior(gb)
    want = get_shader(shader).twin(_inputs(gb, mask, time), resolve_params(shader, params))
    return np.abs(img[mask] - want).max(-1), mask


@requires_gl
def test_glass_total_internal_reflection_takes_the_reflected_ray(rig, env_smooth, pot) -> None:  # type: ignore[no-untyped-def]
    params = {"ior": 0.75, "dispersion": 0.02}
    err, mask = _compare(rig, env_smooth, pot, "glass", params)
    _, gb = rig
    n, v = gb.normal[mask].astype(np.float64), gb.view[mask].astype(np.float64)
    tir = np.all(refract(-v, n, 1 / 0.75) == 0, -1)
    assert tir.sum() > 200  # the hard case is there: GLSL's refract returns vec3(0)
    assert err.max() < 2e-3, f"max |GLSL - twin| = {err.max():.2e}"
    # Under TIR the light cannot leave: the pixel is the (rotated, scaled) reflection.
    refl = 1.7 * smooth_env(reflect(-v[tir], n[tir]) @ ROT)
    img = rig[0].render(
        pot,
        env_smooth,
        CAMERA,
        "glass",
        MODEL,
        False,
        params=params,
        env_rotation=ROT,
        env_intensity=1.7,
    )
    assert np.abs(img[mask][tir] - refl).max() < 2e-3


@requires_gl
@pytest.mark.parametrize("params", [{"interfaces": 2}, {"interfaces": 2, "ior": 1.2}])
def test_glass_two_interfaces_match_twin(rig, env_smooth, pot, params) -> None:  # type: ignore[no-untyped-def]
    err, mask = _compare(rig, env_smooth, pot, "glass", params)
    # Where the exit point projects onto a texel boundary, float32 and float64 may read
    # neighbouring back-face texels: allow a few such pixels, none far off.
    assert (err > 2e-3).mean() < 0.01, f"{(err > 2e-3).mean():.2%} pixels differ"
    assert np.median(err) < 1e-4
    r, gb = rig
    a = r.render(pot, env_smooth, CAMERA, "glass", MODEL, False, params=params)
    b = r.render(pot, env_smooth, CAMERA, "glass", MODEL, False, params={})
    assert np.abs(a - b)[mask].max() > 0.05  # the second interface changes the image


@requires_gl
@pytest.mark.parametrize("time", [0.0, 0.3])
def test_bubble_matches_twin(rig, env_smooth, pot, time) -> None:  # type: ignore[no-untyped-def]
    params = {"thickness": 420.0, "swirl": 250.0, "swirl_scale": 2.0}
    err, _ = _compare(rig, env_smooth, pot, "bubble", params, time)
    assert err.max() < 2e-3, f"max |GLSL - twin| = {err.max():.2e}"


@requires_gl
def test_bubble_white_furnace_and_animation(env_smooth) -> None:  # type: ignore[no-untyped-def]
    one = CubeMap(np.ones((6, 16, 16, 3), np.float32))
    sphere = uv_sphere(1.0, 32, 64)
    r = Renderer((64, 48), msaa=0)
    try:
        img = r.render(sphere, one, CAMERA, shader="bubble", background=False)
        gb = r.gbuffer(sphere, CAMERA)
        np.testing.assert_allclose(img[gb.covered], 1.0, atol=1e-4)  # R + (1 - R) = 1
        frames = [
            r.render(sphere, env_smooth, CAMERA, "bubble", background=False, time=t)
            for t in (0.0, 0.25, 1.0)
        ]
    finally:
        r.release()
    assert np.abs(frames[0] - frames[1]).max() > 1e-3  # the swirls move with time
    np.testing.assert_allclose(frames[0], frames[2], atol=2e-4)  # and loop over a turntable


def test_film_reflectance_is_the_sum_of_multiple_reflections() -> None:
    """Independent peer: the explicit series of the film's internal bounces, per wavelength."""
    n_f = 1.33
    cos_i = np.array([1.0, 0.8, 0.5, 0.2])
    d = np.array([0.0, 120.0, 400.0, 900.0])
    got = film_reflectance(cos_i[:, None], d[None, :], n_f)
    f0 = ((n_f - 1) / (n_f + 1)) ** 2
    big_f = f0 + (1 - f0) * (1 - cos_i) ** 5
    r = np.sqrt(big_f)[:, None, None]
    ct = np.sqrt(1 - (1 - cos_i**2) / n_f**2)[:, None, None]
    for c, lo in enumerate((600.0, 500.0, 400.0)):
        lam = lo + 25.0 * (np.arange(4) + 0.5)
        delta = 4 * np.pi * n_f * d[None, :, None] * ct / lam
        phase = np.exp(1j * delta)
        amp = r + 0j
        bounce = (1 - r**2) * (-r) * phase  # through, reflect inside (-r), back out
        for _ in range(200):
            amp = amp + bounce
            bounce = bounce * (-r) * (-r) * phase
        want = np.mean(np.abs(amp) ** 2, -1)
        np.testing.assert_allclose(got[..., c], want, atol=1e-9)
    assert np.all(got[:, 0] < 1e-12)  # no film, no reflection


@pytest.mark.parametrize(
    ("shader", "params", "match"),
    [
        ("bubble", {"thickness": 0}, "thickness"),
        ("bubble", {"thickness": -5}, "thickness"),
        ("bubble", {"film_ior": 0.5}, "film_ior"),
        ("glass", {"ior": 0}, "ior"),
        ("glass", {"interfaces": 3}, "interfaces"),
        ("glass", {"interfaces": 1.5}, "whole"),
        ("glass", {"ior": 1.0, "dispersion": 1.2}, "dispersion"),
    ],
)
def test_bad_parameters(shader, params, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(EnvshadeError, match=match):
        resolve_params(shader, params)


@requires_gl
def test_cli_bad_film_thickness(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "b.png"
    args = ["render", "--shader", "bubble", "--param", "thickness=0", "-o", str(out)]
    code, err = run_here(capsys, *args)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "thickness" in err
    assert not out.exists()


@requires_gl
def test_a_new_shader_needs_no_renderer_change(pot, env_smooth) -> None:  # type: ignore[no-untyped-def]
    """A shader is one class: registering it is all the renderer needs."""

    class Grey(Shader):
        name = "grey_test"
        program = "diffuse"
        params = {}

        def bind(self, b, p):  # type: ignore[no-untyped-def]
            b.texture("u_irradiance", b.irradiance())
            b.vec3("u_albedo", (0.5, 0.5, 0.5))

    REGISTRY["grey_test"] = Grey()
    r = Renderer((48, 36), msaa=0)
    try:
        a = r.render(pot, env_smooth, CAMERA, shader="grey_test", background=False)
        b = r.render(pot, env_smooth, CAMERA, "diffuse", params={"albedo": 0.5}, background=False)
    finally:
        del REGISTRY["grey_test"]
        r.release()
    np.testing.assert_array_equal(a, b)
