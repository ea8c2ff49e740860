"""Issue 13, data loss: every output all or nothing, under a full disk, kill -9 and signals.

A full disk is RLIMIT_FSIZE in the child (Python ignores SIGXFSZ, so writes fail with EFBIG);
``kill -9`` and signals hit a child whose writes are slowed by ENVSHADE_TEST_WRITE_PAUSE.
"""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from envshade.cli.main import main
from envshade.io import save_env, write_image
from envshade.io.envfiles import load_env

from ..conftest import requires_gl
from ._child import leftovers, one_error_line, run, small_hdr, snapshot, start, wait_for

BAKE = ["--irradiance", "8", "--specular", "8", "--lut", "8", "--sh", "2"]


@pytest.fixture(scope="module")
def hdr(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return small_hdr(tmp_path_factory.mktemp("in") / "in.hdr")


def _main(args: list[str]) -> int:
    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def _assert_failed_cleanly(res, target: Path, folder: Path) -> None:  # type: ignore[no-untyped-def]
    line = one_error_line(res)
    assert str(target) in line and ".tmp-" not in line, line
    assert "wrote" not in res.stdout
    assert not target.exists()
    assert leftovers(folder) == []


@pytest.mark.parametrize("name", ["o.png", "o.jpg", "o.exr", "o.hdr", "o.tif"])
def test_convert_on_a_full_disk_leaves_nothing(hdr: Path, tmp_path: Path, name: str) -> None:
    # Was: PNG "wrote", exit 0, truncated file; JPEG ended the process (exit 1) with a temp.
    target = tmp_path / name
    res = run(["convert", str(hdr), str(target), "--to", "latlong", "--size", "128"], 512)
    _assert_failed_cleanly(res, target, tmp_path)
    assert "cannot write" in res.stderr


def test_faces_on_a_full_disk_keep_the_old_six(hdr: Path, tmp_path: Path) -> None:
    env = load_env(hdr)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    sizes = sorted(p.stat().st_size for p in save_env(env, scratch / "s.hdr", "faces", 32))
    old = save_env(env, tmp_path / "sky.hdr", layout="faces", size=16)
    before = snapshot(tmp_path)
    args = ["convert", str(hdr), str(tmp_path / "sky.hdr"), "--to", "faces", "--size", "32"]
    res = run(args, sizes[2])  # some faces fit, the largest do not
    one_error_line(res)
    assert len(old) == 6 and snapshot(tmp_path) == before and leftovers(tmp_path) == []


def test_info_preview_on_a_full_disk(hdr: Path, tmp_path: Path) -> None:
    target = tmp_path / "p.png"
    res = run(["info", str(hdr), "--preview", str(target)], 4096)
    _assert_failed_cleanly(res, target, tmp_path)


@pytest.mark.parametrize("name", ["m.obj", "m.ply"])
def test_mesh_writers_on_a_full_disk(tmp_path: Path, name: str) -> None:
    # Was: OSError [Errno 28] as a traceback.
    src = tmp_path / "in" / "cube.obj"
    src.parent.mkdir()
    v = [f"v {x} {y} {z}" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    f = ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]
    src.write_text("\n".join(v + f) + "\n")
    target = tmp_path / name
    res = run(["subdivide", str(src), "-o", str(target), "--levels", "3"], 2000)
    _assert_failed_cleanly(res, target, tmp_path)


@requires_gl
@pytest.mark.parametrize("name", ["r.png", "t.gif"])
def test_render_on_a_full_disk(tmp_path: Path, name: str) -> None:
    target = tmp_path / name
    args = ["render", "--model", "sphere", "--size", "48x32", "--msaa", "0", "-o", str(target)]
    if name.endswith(".gif"):
        args += ["--turntable", "2"]
    _assert_failed_cleanly(run(args, 300), target, tmp_path)


def _manifest_names(folder: Path) -> set[str]:
    doc = json.loads((folder / "manifest.json").read_text())
    return {str(f["path"]) for f in doc["files"]} | {"manifest.json"}


def _assert_complete_set(folder: Path, extra: frozenset[str] = frozenset()) -> None:
    """The folder holds exactly the files its manifest lists (plus the user's ``extra``)."""
    listed = _manifest_names(folder)
    assert {p.name for p in folder.iterdir()} == listed | extra


def test_bake_on_a_full_disk_keeps_the_old_set(hdr: Path, tmp_path: Path) -> None:
    out = tmp_path / "bake"
    assert _main(["bake", str(hdr), "-o", str(out), "--layout", "cube-faces", *BAKE]) == 0
    before = snapshot(out)
    res = run(["bake", str(hdr), "-o", str(out), *BAKE, "--lights", "2"], 1500)
    line = one_error_line(res)
    assert str(out) in line and ".tmp-" not in line
    assert snapshot(out) == before and leftovers(tmp_path) == []
    res = run(["bake", str(hdr), "-o", str(tmp_path / "new"), *BAKE], 1500)
    one_error_line(res)
    assert not (tmp_path / "new").exists() and leftovers(tmp_path) == []


def test_rebake_replaces_the_set_and_keeps_the_users_files(hdr: Path, tmp_path: Path) -> None:
    out = tmp_path / "bake"
    assert _main(["bake", str(hdr), "-o", str(out), "--layout", "cube-faces", *BAKE]) == 0
    assert (out / "irradiance_px.exr").is_file()
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    (out / "sub" / "x.txt").write_text("mine too")
    assert _main(["bake", str(hdr), "-o", str(out), *BAKE]) == 0
    _assert_complete_set(out, frozenset({"notes.txt", "sub"}))
    assert not (out / "irradiance_px.exr").exists()  # the old set's files are gone
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "sub" / "x.txt").read_text() == "mine too"
    assert leftovers(tmp_path) == []


def _staged_files(parent: Path) -> int:
    return sum(len(list(d.iterdir())) for d in parent.glob(".bake.tmp-*") if d.is_dir())


@pytest.mark.parametrize("fresh", [True, False])
def test_kill_9_mid_bake_leaves_the_old_set_or_the_new(
    hdr: Path, tmp_path: Path, fresh: bool
) -> None:
    # Was: sh.json and mips without a manifest; an old manifest beside a new sh.json.
    out = tmp_path / "bake"
    if not fresh:
        assert _main(["bake", str(hdr), "-o", str(out), "--layout", "cube-faces", *BAKE]) == 0
    before = snapshot(out) if not fresh else None
    new = [*BAKE, "--lights", "2"]
    for staged in (1, 4, 9):  # after the first file, mid-set, with the manifest staged
        proc = start(["bake", str(hdr), "-o", str(out), *new], ENVSHADE_TEST_WRITE_PAUSE="0.25")
        try:
            wait_for(lambda n=staged: _staged_files(tmp_path) >= n, proc)  # type: ignore[misc]
        finally:
            proc.kill()
            proc.communicate()
        if fresh:
            assert not out.exists()
        else:
            assert snapshot(out) == before
            _assert_complete_set(out)
    res = run(["bake", str(hdr), "-o", str(out), *new])
    assert res.returncode == 0, res.stderr
    _assert_complete_set(out)
    assert "lights.json" in _manifest_names(out)
    assert leftovers(tmp_path) == []  # the killed writers' staging folders are swept


def test_two_concurrent_bakes_leave_one_complete_set(hdr: Path, tmp_path: Path) -> None:
    out = tmp_path / "bake"
    a = start(["bake", str(hdr), "-o", str(out), "--layout", "cube-faces", *BAKE],
              ENVSHADE_TEST_WRITE_PAUSE="0.03")  # fmt: skip
    b = start(["bake", str(hdr), "-o", str(out), *BAKE, "--lights", "3"],
              ENVSHADE_TEST_WRITE_PAUSE="0.03")  # fmt: skip
    for p in (a, b):
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    _assert_complete_set(out)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_mid_bake_cleans_up(hdr: Path, tmp_path: Path, sig: int, code: int) -> None:
    out = tmp_path / "bake"
    assert _main(["bake", str(hdr), "-o", str(out), *BAKE]) == 0
    before = snapshot(out)
    proc = start(["bake", str(hdr), "-o", str(out), "--lights", "2", *BAKE],
                 ENVSHADE_TEST_WRITE_PAUSE="0.25")  # fmt: skip
    wait_for(lambda: _staged_files(tmp_path) >= 2, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    line = one_error_line((proc.returncode, err), code)
    assert "interrupted by SIG" in line and str(out) in line and ".tmp-" not in line
    assert snapshot(out) == before and leftovers(tmp_path) == []


@requires_gl
def test_demo_on_a_full_disk_keeps_the_old_gallery(tmp_path: Path) -> None:
    # Was: 0-byte PNGs in the output folder.
    out = tmp_path / "out"
    out.mkdir()
    write_image(out / "teapot_mirror.png", np.full((4, 4, 3), 0.5, np.float32))
    (out / "manifest.json").write_text(json.dumps({"files": [{"path": "teapot_mirror.png"}]}))
    before = snapshot(out)
    t0 = time.monotonic()
    res = run(["demo", "-o", str(out)], 2000)
    one_error_line(res)
    assert snapshot(out) == before and leftovers(tmp_path) == []
    assert time.monotonic() - t0 < 60
