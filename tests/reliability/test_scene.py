"""Issue 13, scene files: every key known, every value a finite number in range (booleans are
not numbers), and paths relative to the scene file that stay inside its folder."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from envshade.cli.main import main
from envshade.errors import EnvshadeError
from envshade.render.scene import load_scene

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def write_scene(folder: Path, text: str, name: str = "s.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tri.obj").write_text(TRI)
    p = folder / name
    p.write_text(text)
    return p


def render_fails(capsys: pytest.CaptureFixture[str], scene: Path, *extra: str) -> str:
    """``envshade render --scene SCENE`` exits 2 with one line naming the scene; no output."""
    out = scene.parent / "out.png"
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(["render", "--scene", str(scene), "--size", "16x12", "-o", str(out), *extra])
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envshade: error: "), err
    assert str(scene) in lines[0]
    assert not out.exists()
    return lines[0]


OBJ = '[[object]]\nmodel = "tri.obj"\n'


@pytest.mark.parametrize(
    "text, message",
    [
        (
            '[environment]\nmap = "studio"\nexposure = 2\n' + OBJ,
            "[environment]: unknown key(s) expo",
        ),
        ('[environment]\nmaps = "studio"\n' + OBJ, "[environment]: unknown key(s) maps"),
        ("[camera]\nzoom = 2\n" + OBJ, "[camera]: unknown key(s) zoom"),
        (OBJ + "colour = 1\n", "[[object]] 1: unknown key(s) colour"),
        ("fov = 40\n" + OBJ, "unknown section(s) fov"),
        ("[lights]\nn = 1\n" + OBJ, "unknown section(s) lights"),
        (OBJ + "[object.params]\nshine = 3\n", "unknown parameter 'shine'"),
        ("[camera]\ndistance = true\n" + OBJ, "[camera] distance must be a real number, not bool"),
        ("[camera]\nfov = false\n" + OBJ, "[camera] fov must be a real number, not bool"),
        (OBJ + "scale = true\n", "[[object]] 1 scale[0] must be a real number, not bool"),
        (OBJ + "translate = [0, true, 0]\n", "[[object]] 1 translate[1] must be a real number"),
        (OBJ + "[object.params]\ndynamic = true\n", "'dynamic': expected a number, got true"),
        (OBJ + "[object.params]\ncube_size = true\n", "'cube_size': expected a number, got true"),
        ('[camera]\ndistance = "5"\n' + OBJ, "[camera] distance must be a real number, not str"),
        ("[camera]\ndistance = 0\n" + OBJ, "[camera] distance must be > 0 and <= 1e+12, got 0"),
        ("[camera]\ndistance = -3\n" + OBJ, "[camera] distance must be > 0"),
        ("[camera]\nfov = 500\n" + OBJ, "[camera] fov must be > 0 and < 179, got 500"),
        ("[camera]\nfov = 0\n" + OBJ, "[camera] fov must be > 0"),
        ("[camera]\nazimuth = nan\n" + OBJ, "[camera] azimuth must be a finite number, got nan"),
        ("[camera]\nelevation = 95\n" + OBJ, "[camera] elevation must be >= -90 and <= 90"),
        ("[camera]\ntarget = [0, inf, 0]\n" + OBJ, "[camera] target[1] must be a finite number"),
        ("[camera]\ntarget = [0, 0]\n" + OBJ, "[camera] target needs 3 numbers"),
        (OBJ + "scale = 0\n", "[[object]] 1 scale[0] must be >= 1e-06 and <= 1e+06, got 0"),
        (OBJ + "scale = [1, 0, 1]\n", "[[object]] 1 scale[1] must be >= 1e-06"),
        (OBJ + "scale = -1\n", "[[object]] 1 scale[0] must be >= 1e-06"),
        (OBJ + "rotate = [0, nan, 0]\n", "[[object]] 1 rotate[1] must be a finite number"),
        (
            OBJ + 'shader = "mirror"\n[object.params]\ndynamic = 1\ncube_size = 0\n',
            "parameter 'cube_size' must be >= 1 and <= 4096, got 0",
        ),
        (OBJ + "[object.params]\ncube_size = 2.5\n", "'cube_size' must be a whole number, got 2.5"),
        (OBJ + "[object.params]\ndynamic = nan\n", "'dynamic' must be a finite number, got nan"),
        (
            '[[object]]\nmodel = "tri.obj"\nshader = "pbr"\n[object.params]\nroughness = 2\n',
            "'roughness' must be >= 0 and <= 1, got 2",
        ),  # fmt: skip
        ("[[object]]\nmodel = 3\n", "[[object]] 1 model must be a string, got 3"),
        ("[environment]\nmap = 1\n" + OBJ, "[environment] map must be a string, got 1"),
        ('environment = "studio"\n' + OBJ, "[environment] must be a table"),
        ("[[object]]\nshader = 'mirror'\n", "[[object]] 1 has no 'model'"),
        ("[camera]\n", "needs at least one [[object]] table"),
        ("[[object]\n", "malformed TOML"),
    ],
)
def test_bad_values_name_the_file_and_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    p = write_scene(tmp_path, text)
    with pytest.raises(EnvshadeError) as exc:
        load_scene(p, detail=2)
    assert str(exc.value).startswith(f"{p}: ") and message in str(exc.value), str(exc.value)
    assert message in render_fails(capsys, p)


def test_valid_values_give_the_camera_and_transform_asked_for(tmp_path: Path) -> None:
    p = write_scene(
        tmp_path,
        "[camera]\nazimuth = 90\nelevation = 0\ndistance = 5\nfov = 30\ntarget = [0, 0, 0]\n"
        + OBJ
        + "scale = [1, 2, 3]\ntranslate = [1.5, 0, 0]\n[object.params]\ncube_size = 64\n"
        "dynamic = 1\n",
    )
    sc = load_scene(p, detail=2)
    cam = sc.camera
    assert cam is not None
    np.testing.assert_allclose(cam.eye, [5, 0, 0], atol=1e-12)  # azimuth 90: on +X
    np.testing.assert_allclose(cam.fov_y, np.radians(30))
    np.testing.assert_allclose(np.diag(sc.objects[0].transform)[:3], [1, 2, 3])
    assert sc.objects[0].material.resolved()["cube_size"] == 64


# -- paths -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "entry",
    [
        '[[object]]\nmodel = "../../etc/passwd"\n',
        '[[object]]\nmodel = "/etc/passwd"\n',
        '[[object]]\nmodel = "sub/../../outside.obj"\n',
        '[environment]\nmap = "../env.hdr"\n' + OBJ,
        '[environment]\nmap = "/etc/passwd"\n' + OBJ,
        OBJ + 'shader = "toon"\n[object.params]\ndiffuse_ramp = "../ramp.png"\n',
    ],
)
def test_paths_may_not_leave_the_scene_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], entry: str
) -> None:
    (tmp_path / "outside.obj").write_text(TRI)
    p = write_scene(tmp_path / "a" / "scene", entry)
    with pytest.raises(EnvshadeError, match="leads outside the scene's folder .* --allow-outside"):
        load_scene(p, detail=2)
    assert "leads outside the scene's folder" in render_fails(capsys, p)


def test_symlinks_pointing_out_are_refused_unless_allowed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    outside = tmp_path / "private"
    outside.mkdir()
    (outside / "secret.obj").write_text(TRI)
    folder = tmp_path / "scene"
    p = write_scene(folder, '[[object]]\nmodel = "link.obj"\n[[object]]\nmodel = "d/secret.obj"\n')
    os.symlink(outside / "secret.obj", folder / "link.obj")
    os.symlink(outside, folder / "d")
    with pytest.raises(EnvshadeError, match=r"\[\[object\]\] 1 model 'link.obj' leads outside"):
        load_scene(p, detail=2)
    (folder / "link.obj").unlink()
    os.symlink("tri.obj", folder / "link.obj")  # a link that stays inside is fine
    with pytest.raises(EnvshadeError, match=r"\[\[object\]\] 2 model 'd/secret.obj' leads out"):
        load_scene(p, detail=2)
    assert "leads outside" in render_fails(capsys, p)
    sc = load_scene(p, detail=2, allow_outside_paths=True)
    assert len(sc.objects) == 2


def test_allow_outside_paths_on_the_command_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "outside.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    p = write_scene(tmp_path / "scene", '[[object]]\nmodel = "../outside.obj"\n')
    assert "leads outside" in render_fails(capsys, p)
    line = render_fails(capsys, p, "--allow-outside-paths")  # now read: a broken mesh
    assert "outside.obj:4: face corner '9' refers to vertex (v) 9" in line


def test_paths_are_relative_to_the_scene_file_not_the_working_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from PIL import Image

    folder = tmp_path / "scene"
    (folder / "models").mkdir(parents=True)
    (folder / "models" / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    Image.fromarray(np.full((1, 4, 3), 200, np.uint8)).save(folder / "ramp.png")
    write_scene(
        folder,
        '[[object]]\nmodel = "models/quad.obj"\nshader = "toon"\n'
        '[object.params]\ndiffuse_ramp = "ramp.png"\n',
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = load_scene(Path("..") / "scene" / "s.toml", detail=2)
    assert sc.objects[0].mesh.face_sizes.tolist() == [4]
    ramp = sc.objects[0].material.resolved()["diffuse_ramp"]
    assert ramp.shape == (4, 3) and np.all(ramp > 0.5)  # the image, sRGB-decoded


def test_gltf_buffers_and_images_stay_inside_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import trimesh

    folder = tmp_path / "scene"
    folder.mkdir()
    tm = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]], process=False)
    files = tm.export(file_type="gltf")  # {"model.gltf": ..., "gltf_buffer_<hash>.bin": ...}
    for name, data in files.items():
        (folder / name).write_bytes(data)
    p = write_scene(folder, '[[object]]\nmodel = "model.gltf"\n')
    assert load_scene(p, detail=2).objects[0].mesh.n_faces == 1  # a buffer beside it: fine
    doc = json.loads((folder / "model.gltf").read_text())
    (tmp_path / "outside.bin").write_bytes(b"\0" * 64)
    doc["buffers"][0]["uri"] = "..%2Foutside.bin"  # percent-encoded '../'
    (folder / "model.gltf").write_text(json.dumps(doc))
    with pytest.raises(EnvshadeError, match=r"model.gltf'?: buffers uri '..%2Foutside.bin' leads"):
        load_scene(p, detail=2)
    assert "leads outside the scene's folder" in render_fails(capsys, p)
