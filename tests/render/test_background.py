"""Backgrounds and the environment's frame: colours written exactly, alpha, rotation, gain.

The tone map applies to rendered radiance only: a background colour comes out of an 8-bit
file as the very code it was given; ``--background none`` writes coverage as alpha. The
environment turns in the shaders with the convention of ``convert --rotate`` (radiance from
d moves to R d) and scales linearly with ``env_intensity``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import envshade
from envshade import shade
from envshade.envmap import cube_texel_directions, rotation_matrix
from envshade.geom import uv_sphere
from envshade.io import read_image
from envshade.render import Scene, load_scene, orbit_camera
from envshade.render.gl import Renderer
from tests.cli.test_render_cli import run_here
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA, bake, smooth_env

SIZE = (96, 72)
ROT_DEG = (70.0, 25.0, -40.0)
R = rotation_matrix(*np.radians(ROT_DEG))


def _turned(d: np.ndarray) -> np.ndarray:
    """The smooth field turned by R: L'(w) = L(R^T w) (rows: w @ R)."""
    return smooth_env(np.asarray(d) @ R)


def test_convention_is_convert_rotate() -> None:
    """The oracle below is the convention of ``convert --rotate`` (EnvMap.rotated)."""
    env = bake(smooth_env, 64)
    d = cube_texel_directions(16).reshape(-1, 3)
    got = np.asarray(env.rotated(R).sample(d))[..., :3]
    assert np.abs(got - _turned(d)).max() < 5e-3


@pytest.fixture(scope="module")
def flat():  # type: ignore[no-untyped-def]
    r = Renderer(SIZE, msaa=0, env_mipmaps=False)
    yield r
    r.release()


@requires_gl
def test_rotated_skybox_and_mirror_match_the_turned_field(flat, env_smooth, pot) -> None:  # type: ignore[no-untyped-def]
    sky = flat.render(Scene(), env_smooth, CAMERA, env_rotation=ROT_DEG)
    want_env = bake(_turned, 64)
    sky_want = flat.render(Scene(), want_env, CAMERA)
    assert np.abs(sky - sky_want).max() < 2e-3
    assert np.abs(sky - flat.render(Scene(), env_smooth, CAMERA)).max() > 0.1  # it did turn
    img = flat.render(pot, env_smooth, CAMERA, background=False, env_rotation=R)
    gb = flat.gbuffer(pot, CAMERA)
    m = gb.covered
    want = shade.mirror(gb.normal[m], gb.view[m], _turned)
    assert np.abs(img[m] - want).max() < 2e-3


@requires_gl
@pytest.mark.parametrize("shader", ["mirror", "diffuse", "sh", "pbr", "glass"])
def test_env_intensity_scales_radiance(flat, env_smooth, pot, shader) -> None:  # type: ignore[no-untyped-def]
    one = flat.render(pot, env_smooth, CAMERA, shader=shader)
    two = flat.render(pot, env_smooth, CAMERA, shader=shader, env_intensity=2.5)
    np.testing.assert_allclose(two, 2.5 * one, rtol=1e-5, atol=1e-6)


@requires_gl
def test_transparent_background_is_coverage(env_smooth) -> None:  # type: ignore[no-untyped-def]
    sphere = uv_sphere(1.0, 24, 48)
    cam = orbit_camera(0.0, 0.0, 4.0)
    r = Renderer(SIZE, msaa=4)
    try:
        rgba = r.render(sphere, env_smooth, cam, background="none")
        rgb = r.render(sphere, env_smooth, cam, background=False)
    finally:
        r.release()
    assert rgba.shape == (*SIZE[::-1], 4)
    a = rgba[..., 3]
    assert a[0, 0] == 0.0 and a[SIZE[1] // 2, SIZE[0] // 2] == 1.0
    edge = (a > 0) & (a < 1)
    assert edge.sum() > 20  # MSAA gives fractional coverage on the silhouette
    np.testing.assert_allclose(rgba[..., :3], rgb, atol=1e-6)  # premultiplied over black


@requires_gl
@pytest.mark.parametrize("colour", ["#ffffff", "#3366cc", "#808080"])
def test_background_colour_written_exactly(tmp_path: Path, capsys, colour) -> None:  # type: ignore[no-untyped-def]
    png = tmp_path / "a.png"
    args = ["render", "--shader", "mirror", "--size", "64x48", "--background", colour]
    code, err = run_here(capsys, *args, "--exposure", "1", "-o", str(png))
    assert code == 0, err
    with Image.open(png) as im:
        px = np.asarray(im.convert("RGB"))
    want = [int(colour[k : k + 2], 16) for k in (1, 3, 5)]
    assert (px[0, 0] == want).all() and (px[-1, -1] == want).all()
    assert (px[24, 32] != want).any()  # the teapot is rendered (and tone-mapped)
    exr = tmp_path / "a.exr"
    code, err = run_here(capsys, *args, "-o", str(exr))
    assert code == 0, err
    from envshade._imaging import srgb_decode

    lin = read_image(exr)
    np.testing.assert_allclose(lin[0, 0], srgb_decode(np.array(want) / 255.0), atol=1e-6)


@requires_gl
def test_background_none_writes_alpha(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    for name in ("a.png", "a.exr"):
        out = tmp_path / name
        code, err = run_here(
            capsys, "render", "--size", "64x48", "--background", "none", "-o", str(out)
        )
        assert code == 0, err
        if name.endswith(".png"):
            with Image.open(out) as im:
                assert im.mode == "RGBA"
                a = np.asarray(im)[..., 3]
            assert a[0, 0] == 0 and a[24, 32] == 255
        else:
            img = read_image(out, keep_alpha=True)
            assert img.shape == (48, 64, 4)
            assert img[0, 0, 3] == 0.0 and img[24, 32, 3] == 1.0
            assert np.all(img[0, 0, :3] == 0.0)  # premultiplied


@requires_gl
@pytest.mark.parametrize(
    "args",
    [
        ["--background", "sky-blue"],
        ["--background", "none", "-o", "NAME.jpg"],
        ["--env-rotate", "10,nan,0"],
        ["--env-rotate", "10,20"],
        ["--env-intensity", "-1"],
        ["--env-intensity", "inf"],
    ],
)
def test_bad_background_and_environment_values(tmp_path: Path, capsys, args) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "x.png"
    args = [a.replace("NAME", str(tmp_path / "x")) for a in args]
    if "-o" not in args:
        args += ["-o", str(out)]
    code, err = run_here(capsys, "render", "--size", "32x24", *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envshade: error:"), err
    assert not any(tmp_path.iterdir())


def test_scene_file_environment_keys(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(
        '[environment]\nmap = "studio"\nrotate = [90, 0, 0]\nintensity = 0.5\n'
        'background = "#ff0000"\n[[object]]\nmodel = "sphere"\n'
    )
    sc = load_scene(p, detail=4)
    np.testing.assert_allclose(sc.env_rotation, rotation_matrix(np.pi / 2, 0, 0))
    assert sc.env_intensity == 0.5 and sc.background == (1.0, 0.0, 0.0)
    for bad in ('rotate = [1, "x", 0]', "intensity = -2", 'background = "plaid"', "spin = 1"):
        p.write_text(f"[environment]\n{bad}\n[[object]]\nmodel = 'sphere'\n")
        with pytest.raises(envshade.EnvshadeError) as exc:
            load_scene(p, detail=4)
        assert "environment" in str(exc.value)


def test_api_background_colour_keeps_coverage(env_smooth, pot) -> None:  # type: ignore[no-untyped-def]
    img = envshade.render(pot, env_smooth, size=(48, 36), background="#ffffff", msaa=0)
    assert np.all(img[0, 0] == 1.0)
    png = img._repr_png_()
    import io

    with Image.open(io.BytesIO(png)) as im:
        assert tuple(np.asarray(im.convert("RGB"))[0, 0]) == (255, 255, 255)


@requires_gl
def test_scene_file_background_and_cli_override(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    scene = tmp_path / "s.toml"
    scene.write_text(
        '[environment]\nmap = "studio"\nbackground = "none"\nrotate = [30, 0, 0]\n'
        '[[object]]\nmodel = "sphere"\nshader = "bubble"\n'
    )
    out = tmp_path / "s.png"
    code, err = run_here(capsys, "render", "--scene", str(scene), "--size", "48x36", "-o", str(out))
    assert code == 0, err
    with Image.open(out) as im:
        assert im.mode == "RGBA" and np.asarray(im)[0, 0, 3] == 0
    code, err = run_here(
        capsys,
        "render",
        "--scene",
        str(scene),
        "--size",
        "48x36",
        "--background",
        "#00ff00",
        "-o",
        str(out),
    )
    assert code == 0, err
    with Image.open(out) as im:
        assert im.mode == "RGB" and tuple(np.asarray(im)[0, 0]) == (0, 255, 0)


@requires_gl
def test_dynamic_cube_holds_the_turned_environment(flat, env_smooth, pot) -> None:  # type: ignore[no-untyped-def]
    """A dynamic cube is rendered in the world frame (the environment already turned and
    scaled), so a lone dynamic mirror looks like the static one under the same turn."""
    scene = Scene(env=env_smooth, env_rotation=R, env_intensity=1.5)
    obj = scene.add(pot, "mirror", {"dynamic": 1, "cube_size": 128})
    dyn = flat.render(scene, env_smooth, CAMERA, background=False)
    obj.material.params["dynamic"] = 0
    static = flat.render(scene, env_smooth, CAMERA, background=False)
    m = flat.gbuffer(pot, CAMERA).covered
    wrong = flat.render(pot, env_smooth, CAMERA, background=False, env_intensity=1.5)
    err = np.abs(dyn[m] - static[m]).mean()  # a cube of a cube, trilinear vs bilinear
    assert err < 0.02
    assert np.abs(dyn[m] - wrong[m]).mean() > 5 * err  # the turn is there, once
