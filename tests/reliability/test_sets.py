"""Issue 13, data loss, sets of files: ``bake`` and ``demo`` are all or nothing.

A full disk is RLIMIT_FSIZE in the child; ``kill -9`` and signals hit a child whose writes are
slowed by ENVSHADE_TEST_WRITE_PAUSE, at several instants of the set.
"""

from __future__ import annotations

import json
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from envshade.cli.main import main
from envshade.io import write_image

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


def _manifest_names(folder: Path) -> set[str]:
    doc = json.loads((folder / "manifest.json").read_text())
    return {str(f["path"]) for f in doc["files"]} | {"manifest.json"}


def _assert_complete_set(folder: Path, extra: frozenset[str] = frozenset()) -> None:
    """The folder holds exactly the files its manifest lists (plus the user's ``extra``)."""
    listed = _manifest_names(folder)
    assert {p.name for p in folder.iterdir()} == listed | extra


def test_bake_on_a_full_disk_keeps_the_old_set(hdr: Path, tmp_path: Path) -> None:
    out = tmp_path / "bake"
    assert _main(["bake", str(hdr), "-o", str(out), "--to", "cube-faces", *BAKE]) == 0
    before = snapshot(out)
    res = run(["bake", str(hdr), "-o", str(out), *BAKE, "--lights", "2"], 1500)
    line = one_error_line(res)
    assert str(out) in line and ".tmp-" not in line
    assert snapshot(out) == before and leftovers(tmp_path) == []


def test_rebake_replaces_the_set_and_keeps_the_users_files(hdr: Path, tmp_path: Path) -> None:
    out = tmp_path / "bake"
    assert _main(["bake", str(hdr), "-o", str(out), "--to", "cube-faces", *BAKE]) == 0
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


def _kill_at(hdr: Path, out: Path, args: list[str], staged: int) -> None:
    """Start a bake into ``out`` and kill -9 it once ``staged`` files are staged."""
    proc = start(["bake", str(hdr), "-o", str(out), *args], ENVSHADE_TEST_WRITE_PAUSE="0.1")
    try:
        wait_for(lambda: _staged_files(out.parent) >= staged, proc)
    finally:
        proc.kill()
        proc.communicate()


def _old_or_new(out: Path, before: dict[str, bytes] | None) -> None:
    """The old set untouched (or no folder), or else the whole new set (with lights.json)."""
    if before is None and not out.exists():
        return
    if before is not None and snapshot(out) == before:
        _assert_complete_set(out)
        return
    _assert_complete_set(out)  # the kill came after the swap (a slow machine)
    assert "lights.json" in _manifest_names(out)


def test_kill_9_mid_bake_leaves_the_old_set_or_the_new(hdr: Path, tmp_path: Path) -> None:
    # Was: sh.json and mips without a manifest; an old manifest beside a new sh.json.
    out = tmp_path / "bake"
    new = [*BAKE, "--lights", "2"]  # 9 files with the manifest
    _kill_at(hdr, out, new, 1)  # after the first file
    assert not out.exists()
    _kill_at(hdr, out, new, 9)  # everything staged, about to be swapped in
    _old_or_new(out, None)
    shutil.rmtree(out, ignore_errors=True)
    assert _main(["bake", str(hdr), "-o", str(out), "--to", "cube-faces", *BAKE]) == 0
    before = snapshot(out)
    _kill_at(hdr, out, new, 5)  # mid-set
    assert snapshot(out) == before
    _assert_complete_set(out)
    _kill_at(hdr, out, new, 9)
    _old_or_new(out, before)
    res = run(["bake", str(hdr), "-o", str(out), *new])
    assert res.returncode == 0, res.stderr
    _assert_complete_set(out)
    assert "lights.json" in _manifest_names(out)
    assert not (out / "irradiance_px.exr").exists()  # the old set's files are gone
    assert leftovers(tmp_path) == []  # the killed writers' staging folders are swept


def test_two_concurrent_bakes_leave_one_complete_set(hdr: Path, tmp_path: Path) -> None:
    out = tmp_path / "bake"
    a = start(["bake", str(hdr), "-o", str(out), "--to", "cube-faces", *BAKE],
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
    doc = {"generator": "envshade demo", "files": [{"path": "teapot_mirror.png"}]}
    (out / "manifest.json").write_text(json.dumps(doc))
    before = snapshot(out)
    t0 = time.monotonic()
    res = run(["demo", "-o", str(out)], 2000)
    one_error_line(res)
    assert snapshot(out) == before and leftovers(tmp_path) == []
    assert time.monotonic() - t0 < 60


def test_a_set_never_replaces_the_current_folder(
    hdr: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # Swapping the folder a shell stands in would strand it in a deleted folder: refused.
    work = tmp_path / "work"
    work.mkdir()
    (work / "notes.txt").write_text("mine")
    monkeypatch.chdir(work)
    assert _main(["bake", str(hdr), "-o", ".", *BAKE]) == 2
    line = one_error_line((2, capsys.readouterr().err))
    assert "is the current folder" in line
    assert sorted(p.name for p in work.iterdir()) == ["notes.txt"] and leftovers(tmp_path) == []


def test_a_manifest_not_ours_is_left_alone(
    hdr: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bake"
    out.mkdir()
    for doc in ({"name": "my web app", "files": []}, {"generator": "envshade demo", "files": []}):
        (out / "manifest.json").write_text(json.dumps(doc))
        before = snapshot(out)
        assert _main(["bake", str(hdr), "-o", str(out), *BAKE]) == 2
        line = one_error_line((2, capsys.readouterr().err))
        assert "not written by envshade bake" in line
        assert snapshot(out) == before and leftovers(tmp_path) == []
