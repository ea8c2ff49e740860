"""``envshade convert`` / ``envshade info``: outputs, and one-line errors with exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from envshade import load_env
from envshade.cli.main import main
from envshade.envmap import procedural
from envshade.io import read_image, save_env, write_image


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def pano(tmp_path: Path) -> Path:
    env = procedural.sky(np.radians(25), 3.0, height=32)
    (p,) = save_env(env, tmp_path / "sky.exr")
    return p


def test_convert_every_layout_and_back(tmp_path: Path, pano: Path, capsys) -> None:
    src = load_env(pano)
    for layout in ("hcross", "vcross", "hstrip", "vstrip", "mirrorball", "angular",
                   "spheremap", "paraboloid", "octahedral", "latlong"):  # fmt: skip
        out = tmp_path / f"o_{layout}.exr"
        code, text, err = run(["convert", pano, out, "--to", layout, "--size", 16], capsys)
        assert code == 0, err
        assert out.is_file() and f"-> {layout}" in text
        back = load_env(out)  # the file records its layout: no hint needed
        assert np.allclose(back.power(), src.power(), rtol=5e-3)
    code, text, err = run(["convert", pano, tmp_path / "cube", "--to", "faces"], capsys)
    assert code == 0 and len(list(tmp_path.glob("cube_*.hdr"))) == 6


def test_convert_rotate(tmp_path: Path, pano: Path, capsys) -> None:
    out = tmp_path / "r.exr"
    assert run(["convert", pano, out, "--to", "latlong", "--rotate", "90,0,0"], capsys)[0] == 0
    a, b = read_image(pano), read_image(out)
    # a yaw of +90 degrees shifts lat-long columns by a quarter turn (u = 0 -> u = 0.75)
    assert np.abs(b - np.roll(a, -a.shape[1] // 4, axis=1)).mean() < 1e-2 * a.mean()


def test_info_json_and_preview(tmp_path: Path, capsys) -> None:
    env = procedural.directional([0.6, 0.48, -0.64], [3, 2, 1], 0.05, height=64)
    (p,) = save_env(env, tmp_path / "d.exr", layout="vcross", size=32)
    code, text, err = run(["info", p, "--json", "--preview", tmp_path / "v.png"], capsys)
    assert code == 0, err
    rec = json.loads(text)
    assert rec["layout"] == "vcross" and (rec["width"], rec["height"]) == (96, 128)
    assert np.allclose(rec["power"], [3, 2, 1], rtol=5e-3)
    assert np.degrees(np.arccos(np.dot(rec["brightest_direction"], [0.6, 0.48, -0.64]))) < 2
    assert rec["brightest_1pct_power_fraction"] > 0.5
    img = read_image(tmp_path / "v.png")
    assert img.shape == (256, 512, 3)
    code, text, _ = run(["info", p], capsys)
    assert code == 0 and "vcross" in text and "stops" in text


def _bad(args: list[str], tmp_path: Path, capsys, expect: str) -> None:
    before = sorted(tmp_path.rglob("*"))
    code, out, err = run(args, capsys)
    assert code == 2, (code, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], err
    assert sorted(tmp_path.rglob("*")) == before  # no output, no temporary files


def test_bad_inputs_one_line_exit_2_no_output(tmp_path: Path, pano: Path, capsys) -> None:
    out = tmp_path / "out.hdr"
    good = tmp_path / "good.hdr"
    write_image(good, np.ones((32, 64, 3), np.float32))
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 3])
    _bad(["convert", cut, out, "--to", "hcross"], tmp_path, capsys, "cut.hdr")
    junk = tmp_path / "junk.exr"
    junk.write_bytes(b"this is not an image at all" * 10)
    _bad(["convert", junk, out, "--to", "hcross"], tmp_path, capsys, "junk.exr")
    odd = tmp_path / "odd.exr"
    write_image(odd, np.ones((30, 50, 3), np.float32))
    _bad(["convert", odd, out, "--to", "latlong"], tmp_path, capsys, "50x30")
    nan = tmp_path / "nan.exr"
    img = np.ones((16, 32, 3), np.float32)
    img[3, 4] = np.nan
    write_image(nan, img)
    _bad(["convert", nan, out, "--to", "hcross"], tmp_path, capsys, "1 non-finite texels")
    _bad(["info", nan], tmp_path, capsys, "non-finite")
    _bad(["convert", pano, out, "--to", "globe"], tmp_path, capsys, "'globe' is not a layout")
    _bad(["convert", pano, out, "--to", "latlong", "--rotate", "x"], tmp_path, capsys, "--rotate")
    _bad(["info", tmp_path / "missing.hdr"], tmp_path, capsys, "no such file")
    square = tmp_path / "square.exr"
    write_image(square, np.ones((16, 16, 3), np.float32))
    _bad(["info", square], tmp_path, capsys, "with --layout")


def test_fix_nonfinite_says_so(tmp_path: Path, capsys) -> None:
    nan = tmp_path / "nan.exr"
    img = np.ones((16, 32, 3), np.float32)
    img[3, 4] = np.inf
    write_image(nan, img)
    code, _, err = run(
        ["convert", nan, tmp_path / "o.exr", "--to", "hcross", "--fix-nonfinite"], capsys
    )
    assert code == 0, err
    assert err.strip().splitlines() == [
        f"envshade: warning: {nan}: replaced 1 non-finite texels with 0 (first at row 3, column 4)"
    ]


def test_convert_writes_no_cache(tmp_path: Path, capsys, monkeypatch) -> None:
    # Conversion builds nothing worth keeping: no files appear outside the output.
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    env = procedural.sky(np.radians(25), 3.0, height=48)
    (src,) = save_env(env, tmp_path / "in.exr")
    a = tmp_path / "a.exr"
    assert run(["convert", src, a, "--to", "octahedral", "--size", 40], capsys)[0] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.exr", "in.exr"]
