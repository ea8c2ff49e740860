"""``envshade render``: outputs, scenes, model formats, and bad input (one line, exit 2)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envshade.io import read_image
from tests.conftest import requires_gl


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "envshade.cli", *args], capture_output=True, text=True, timeout=300
    )


def run_here(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    """The CLI in this process (faster than a subprocess): (exit code, stderr)."""
    from envshade.cli.main import main

    try:
        main(list(args))
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


@requires_gl
def test_png_exr_and_gif(tmp_path: Path) -> None:
    png = tmp_path / "a.png"
    r = run(
        "render",
        "--shader",
        "toon",
        "--size",
        "64x48",
        "--model",
        "torus",
        "--param",
        "color=#3366cc",
        "--param",
        "outline=1",
        "-o",
        str(png),
    )
    assert r.returncode == 0, r.stderr
    assert read_image(png).shape == (48, 64, 3)
    exr = tmp_path / "a.exr"
    r = run(
        "render",
        "--shader",
        "mirror",
        "--size",
        "32x24",
        "--model",
        "sphere",
        "--camera",
        "0,0,5",
        "--exposure",
        "3",
        "-o",
        str(exr),
    )
    assert r.returncode == 0, r.stderr
    lin = read_image(exr)
    assert lin.dtype == np.float32 and lin.max() > 1.0  # linear radiance, not exposed
    gif = tmp_path / "t.gif"
    r = run("render", "--shader", "sh", "--size", "32x24", "--turntable", "4", "-o", str(gif))
    assert r.returncode == 0, r.stderr
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 4


@requires_gl
def test_mp4_turntable(tmp_path: Path) -> None:
    mp4 = tmp_path / "t.mp4"
    r = run("render", "--shader", "diffuse", "--size", "33x25", "--turntable", "3", "-o", str(mp4))
    assert r.returncode == 0, r.stderr
    assert mp4.stat().st_size > 100


@requires_gl
def test_scene_file_and_gltf_model(tmp_path: Path) -> None:
    import trimesh

    glb = tmp_path / "box.glb"
    trimesh.creation.box((1.0, 1.0, 1.0)).export(glb)
    scene = tmp_path / "s.toml"
    scene.write_text(
        """
[environment]
map = "studio"
[camera]
azimuth = 30
elevation = 20
[[object]]
model = "teapot"
shader = "sh"
[object.params]
albedo = [0.9, 0.5, 0.2]
[[object]]
model = "box.glb"
shader = "glass"
translate = [3.0, 0.5, 0.0]
rotate = [0, 45, 0]
scale = 0.8
"""
    )
    out = tmp_path / "s.png"
    r = run("render", "--scene", str(scene), "--size", "64x48", "--msaa", "0", "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert out.exists()


BAD_SCENES = {
    "syntax": "[[object]\nmodel = 'teapot'",
    "no objects": "[environment]\nmap = 'studio'\n",
    "bad shader": "[[object]]\nmodel = 'teapot'\nshader = 'plastic'\n",
    "bad param": "[[object]]\nmodel = 'teapot'\n[object.params]\nshine = 3\n",
    "bad vector": "[[object]]\nmodel = 'teapot'\ntranslate = [1, 2]\n",
    "missing model": "[[object]]\nmodel = 'nothere.obj'\n",
    "unknown key": "[[object]]\nmodel = 'teapot'\ncolour = 1\n",
}


@requires_gl
@pytest.mark.parametrize(
    "args",
    [
        ["--shader", "plastic"],
        ["--shader", "toon", "--param", "shine=3"],
        ["--shader", "toon", "--param", "outline"],
        ["--shader", "pbr", "--param", "roughness=rough"],
        ["--shader", "pbr", "--param", "roughness=2"],
        ["--model", "missing.obj"],
        ["--model", "BROKEN"],
        ["--env", "missing.hdr"],
        ["--size", "big"],
        ["--camera", "1,2,3,4"],
        ["--tonemap", "filmic"],
        ["--turntable", "5"],
    ],
    ids=lambda a: " ".join(a),
)
def test_bad_input_one_line_exit_2_nothing_written(
    tmp_path: Path, args: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv 1 0 0\nf 1 2 9\n")
    args = [str(broken) if a == "BROKEN" else a for a in args]
    out = tmp_path / "out.png"
    code, err = run_here(capsys, "render", "--size", "32x24", *args, "-o", str(out))
    assert code == 2, (code, err)
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("envshade: error:")
    assert not out.exists() and list(tmp_path.iterdir()) == [broken]


@requires_gl
@pytest.mark.parametrize("name", list(BAD_SCENES))
def test_malformed_scene_file(
    tmp_path: Path, name: str, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = tmp_path / "bad.toml"
    scene.write_text(BAD_SCENES[name])
    out = tmp_path / "out.png"
    code, err = run_here(capsys, "render", "--scene", str(scene), "--size", "32x24", "-o", str(out))
    assert code == 2, (name, err)
    assert len(err.strip().splitlines()) == 1, err
    assert str(scene) in err
    assert not out.exists()


def test_unreadable_gltf(tmp_path: Path) -> None:
    """In a subprocess: the real entry point, exit code and stderr."""
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    out = tmp_path / "o.png"
    r = run("render", "--model", str(bad), "--size", "16x16", "-o", str(out))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert str(bad) in r.stderr and not out.exists()
