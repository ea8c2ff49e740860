"""Layout records in env files: what is written, who reads it, hints, and bad input.

Every reader of an environment (load_env, info, convert, bake, render, scene files) reads the
layout a file records before any hint or aspect rule; files from other tools (no record) keep
the hint/aspect rules. Bad input is one line, exit 2, nothing written, naming the option of the
command that printed it (``layout=`` in Python).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from envshade import EnvshadeError, load_env, save_env
from envshade.cli.main import main
from envshade.envmap import LatLongMap, MirrorBallMap, ParaboloidMap, convert
from envshade.io import load_env_layout, read_image, read_layout, write_image
from envshade.render.scene import load_scene

from ..conftest import HDRI, requires_gl


@pytest.fixture(scope="module")
def sunset_paraboloid() -> ParaboloidMap:
    env = convert(load_env(HDRI / "sunset.hdr"), "paraboloid", 48)
    assert isinstance(env, ParaboloidMap)
    return env


def _run(args: list[object], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def _bad(
    args: list[object], folder: Path, capsys: pytest.CaptureFixture[str], *needles: str
) -> None:
    before = sorted(folder.rglob("*"))
    code, _, err = _run(args, capsys)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("envshade: error:"), err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert sorted(folder.rglob("*")) == before  # nothing written, no temporary files


@pytest.mark.parametrize("ext", [".hdr", ".exr", ".tif", ".png", ".jpg"])
def test_paraboloid_reads_back_as_paraboloid(
    tmp_path: Path, sunset_paraboloid: ParaboloidMap, ext: str
) -> None:
    # The case: a 2:1 paraboloid was read back as lat-long (power 11 % low on sunset).
    (p,) = save_env(sunset_paraboloid, tmp_path / f"par{ext}")
    assert read_layout(p) == "paraboloid"
    back, found = load_env_layout(p)
    assert found == "paraboloid" and isinstance(back, ParaboloidMap)
    if ext in (".hdr", ".exr", ".tif"):
        np.testing.assert_allclose(back.power(), sunset_paraboloid.power(), rtol=1e-2)
        misread = LatLongMap(read_image(p)).power()  # what the aspect rule alone gives
        assert (np.abs(misread / sunset_paraboloid.power() - 1) > 0.05).all()


def test_convert_then_info_and_bake_need_no_hint(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = HDRI / "sunset.hdr"
    par = tmp_path / "par.hdr"
    code, text, err = _run(["convert", src, par, "--to", "paraboloid", "--size", 48], capsys)
    assert code == 0, err
    code, text, err = _run(["info", par, "--json"], capsys)
    assert code == 0, err
    rec = json.loads(text)
    assert rec["layout"] == "paraboloid"
    np.testing.assert_allclose(rec["power"], load_env(src).power(), rtol=1e-2)
    ball = tmp_path / "ball.exr"
    code, text, err = _run(["convert", par, ball, "--to", "mirrorball", "--size", 32], capsys)
    assert code == 0 and "paraboloid -> mirrorball" in text, err
    out = tmp_path / "bake"
    args = ["bake", ball, "-o", out, "--irradiance", "4", "--specular", "0", "--lut", "0"]
    code, _, err = _run(args, capsys)
    assert code == 0, err
    assert read_layout(out / "irradiance.exr") == "hcross"  # bake's outputs record theirs too


def test_hdr_record_line_is_a_valid_radiance_header(tmp_path: Path) -> None:
    import cv2

    rng = np.random.default_rng(5)
    img = (rng.random((8, 16, 3)) * 50).astype(np.float32)
    p = write_image(tmp_path / "rec.hdr", img, layout="octahedral")
    head = p.read_bytes()[:200].split(b"\n")
    assert head[0].startswith(b"#?") and head[1] == b"ENVSHADE_LAYOUT=octahedral"
    fmt = next(k for k, line in enumerate(head) if line.startswith(b"FORMAT="))
    assert head[fmt + 1] == b""  # Walter's rgbe.c wants the blank line right after FORMAT=
    plain = write_image(tmp_path / "plain.hdr", img)
    assert read_layout(plain) is None
    assert p.read_bytes().replace(b"ENVSHADE_LAYOUT=octahedral\n", b"") == plain.read_bytes()
    ours = read_image(p)
    np.testing.assert_array_equal(ours, read_image(plain))
    peer = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)  # an independent RGBE reader
    assert peer is not None and peer.shape == (8, 16, 3)
    np.testing.assert_allclose(peer[..., ::-1], ours, rtol=1e-6)


def test_faces_by_their_names(tmp_path: Path) -> None:
    cube = convert(LatLongMap(np.ones((16, 32, 3), np.float32)), "cube", 4)
    paths = save_env(cube, tmp_path / "room.exr", layout="faces")
    assert {read_layout(q) for q in paths} == {"faces"}
    for given in (tmp_path / "room", tmp_path / "room_ny.exr"):
        assert load_env_layout(given)[1] == "faces"
    # Faces from another tool (no record) are still found by their names.
    for q, face in zip(paths, cube.data, strict=True):
        write_image(tmp_path / q.name.replace("room", "other"), face)
    back, found = load_env_layout(tmp_path / "other_pz.exr")
    assert found == "faces" and np.array_equal(back.data, cube.data)


def test_files_from_other_tools_keep_the_aspect_and_hint_rules(tmp_path: Path) -> None:
    wide = write_image(tmp_path / "wide.hdr", np.ones((8, 16, 3), np.float32))
    assert load_env_layout(wide)[1] == "latlong"
    assert load_env_layout(wide, "paraboloid")[1] == "paraboloid"
    square = write_image(tmp_path / "probe.exr", np.ones((16, 16, 3), np.float32))
    with pytest.raises(EnvshadeError, match="cannot detect the layout of a 16x16 .*layout="):
        load_env(square)
    assert isinstance(load_env(square, "mirrorball"), MirrorBallMap)


def test_bad_layouts_through_the_api(tmp_path: Path, sunset_paraboloid: ParaboloidMap) -> None:
    (par,) = save_env(sunset_paraboloid, tmp_path / "par.exr")
    with pytest.raises(EnvshadeError, match=r"layout='globe' is not a layout; use one of auto,"):
        load_env(par, "globe")
    with pytest.raises(
        EnvshadeError,
        match=r"par.exr: layout='latlong' contradicts the layout the file records \(paraboloid\)",
    ):
        load_env(par, "latlong")
    assert isinstance(load_env(par, "paraboloid"), ParaboloidMap)  # agreeing is fine
    wide = write_image(tmp_path / "wide.exr", np.ones((8, 16, 3), np.float32))
    square = r"wide.exr: cannot read a 16x8 image as mirrorball \(layout='mirrorball' asked for"
    with pytest.raises(EnvshadeError, match=square):
        load_env(wide, "mirrorball")
    odd = write_image(tmp_path / "odd.exr", np.ones((4, 4, 3), np.float32), layout="globe")
    with pytest.raises(EnvshadeError, match="odd.exr: the file records an unknown layout 'globe'"):
        load_env(odd)


def test_bad_layouts_through_every_command(
    tmp_path: Path, sunset_paraboloid: ParaboloidMap, capsys: pytest.CaptureFixture[str]
) -> None:
    src = tmp_path / "in"
    src.mkdir()
    (par,) = save_env(sunset_paraboloid, src / "par.hdr")
    wide = write_image(src / "wide.exr", np.ones((8, 16, 3), np.float32))
    work = tmp_path / "work"
    work.mkdir()
    o = work / "o.exr"
    commands = {
        "info": lambda f, *a: ["info", f, *a],
        "convert": lambda f, *a: ["convert", f, o, "--to", "hcross", *a],
        "bake": lambda f, *a: ["bake", f, "-o", work / "b", *a],
        "render": lambda f, *a: [
            "render",
            "--model",
            "sphere",
            "--detail",
            4,
            "--env",
            f,
            "-o",
            o,
            *a,
        ],  # fmt: skip
    }
    for name, argv in commands.items():
        _bad(argv(par, "--layout", "globe"), work, capsys, "--layout globe is not a layout")
        _bad(argv(par, "--layout", "angular"), work, capsys,
             "--layout angular contradicts the layout the file records (paraboloid)")  # fmt: skip
        probe = "wide.exr: cannot read a 16x8 image as spheremap (--layout spheremap asked"
        _bad(argv(wide, "--layout", "spheremap"), work, capsys, probe)
        if name != "render":  # (render may only be shown a file it can read without a hint)
            _bad(argv(src / "missing.exr"), work, capsys, "no such file")
    _bad(["convert", wide, o, "--to", "latlong", "--from", "octahedral"], work, capsys,
         "(--layout octahedral asked for it)")  # fmt: skip
    _bad(["render", "--layout", "mirrorball", "-o", o], work, capsys,
         "--layout applies to an environment file, not 'studio'")  # fmt: skip


def test_scene_environment_layout_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    write_image(tmp_path / "probe.exr", np.ones((16, 16, 3), np.float32))  # no record
    write_image(tmp_path / "wide.exr", np.ones((8, 16, 3), np.float32))

    def scene(env: str) -> Path:
        p = tmp_path / "scene.toml"
        p.write_text(f'[environment]\n{env}\n[[object]]\nmodel = "sphere"\n')
        return p

    sc = load_scene(scene('map = "probe.exr"\nlayout = "mirrorball"'), detail=4)
    assert isinstance(sc.env, MirrorBallMap)
    for env, needle in [
        ('map = "probe.exr"', "with [environment] layout"),
        ('map = "probe.exr"\nlayout = "globe"', '[environment] layout = "globe" is not a layout'),
        ('map = "wide.exr"\nlayout = "angular"', '([environment] layout = "angular" asked for it)'),
        ('layout = "angular"', "[environment] layout applies to an environment file"),
    ]:
        path = scene(env)
        with pytest.raises(EnvshadeError, match="scene.toml: ") as info:
            load_scene(path, detail=4)
        assert needle in str(info.value)
        _bad(["render", "--scene", path, "-o", tmp_path / "out" / "s.png"], tmp_path, capsys,
             needle)  # fmt: skip


@requires_gl
def test_render_takes_the_hint_for_a_square_probe(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A uniform mirror-ball probe from another tool (no record): the whole sphere of directions
    # has radiance 0.5, so a mirror sphere in front of it renders 0.5 everywhere.
    n = 32
    jj, ii = np.mgrid[0:n, 0:n]
    disc = np.hypot(ii + 0.5 - n / 2, jj + 0.5 - n / 2) < n / 2
    probe = write_image(tmp_path / "probe.exr", np.where(disc[..., None], 0.5, 0.0))
    out = tmp_path / "r.exr"
    args = ["render", "--model", "sphere", "--env", probe, "--layout", "mirrorball"]
    code, _, err = _run([*args, "--size", "32x24", "--msaa", 0, "-o", out], capsys)
    assert code == 0, err
    img = read_image(out)
    assert np.abs(img - 0.5).max() < 0.02, (img.min(), img.max())
