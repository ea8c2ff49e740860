"""Issue 13, data loss, one file at a time: every writer under a full disk leaves nothing.

A full disk is RLIMIT_FSIZE in the child (Python ignores SIGXFSZ, so writes fail with EFBIG).
Sets of files (bake, demo), kill -9 and signals: test_sets.py.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from envshade.io import save_env
from envshade.io.envfiles import load_env

from ..conftest import requires_gl
from ._child import leftovers, limit_file_size, one_error_line, run, small_hdr, snapshot


@pytest.fixture(scope="module")
def hdr(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return small_hdr(tmp_path_factory.mktemp("in") / "in.hdr")


def _assert_failed_cleanly(res, target: Path, folder: Path) -> None:  # type: ignore[no-untyped-def]
    line = one_error_line(res)
    assert str(target) in line and ".tmp-" not in line, line
    assert "wrote" not in res.stdout
    assert not target.exists()
    assert leftovers(folder) == []


@pytest.mark.parametrize("name", ["o.png", "o.jpg"])
def test_convert_on_a_full_disk_leaves_nothing(hdr: Path, tmp_path: Path, name: str) -> None:
    # Was: PNG "wrote", exit 0, truncated file; JPEG ended the process (exit 1) with a temp.
    target = tmp_path / name
    res = run(["convert", str(hdr), str(target), "--to", "latlong", "--size", "128"], 512)
    _assert_failed_cleanly(res, target, tmp_path)
    assert "cannot write" in res.stderr


_WRITERS = """
import sys
import numpy as np
from pathlib import Path
from envshade.errors import EnvshadeError
from envshade.geom import uv_sphere
from envshade.geom.nurbs_shapes import nurbs_sphere
from envshade.io import write_image, write_mesh
from envshade.io.surface_json import write_surfaces

d = Path(sys.argv[1])
img = np.random.default_rng(0).uniform(0.0, 1.0, (128, 256, 3)).astype(np.float32)
mesh = uv_sphere(1.0, 32, 64)
jobs = {
    "o.exr": lambda p: write_image(p, img),
    "o.hdr": lambda p: write_image(p, img),
    "o.tif": lambda p: write_image(p, img),
    "o.jpeg": lambda p: write_image(p, img),
    "m.ply": lambda p: write_mesh(p, mesh),
    "m.obj": lambda p: write_mesh(p, mesh),
    "s.json": lambda p: write_surfaces(p, [nurbs_sphere()]),
}
for name, job in jobs.items():
    try:
        job(d / name)
        print(name, "wrote")
    except EnvshadeError as exc:
        print(name, "error", exc)
"""


def test_every_writer_on_a_full_disk(tmp_path: Path) -> None:
    # Was: truncated files at the final path, tracebacks (OSError [Errno 28]), an aborted process.
    res = subprocess.run(
        [sys.executable, "-c", _WRITERS, str(tmp_path)],
        capture_output=True, text=True, timeout=120, preexec_fn=limit_file_size(512),
    )  # fmt: skip
    assert res.returncode == 0 and res.stderr == "", res.stderr
    lines = res.stdout.splitlines()
    assert len(lines) == 7, res.stdout
    for ln in lines:
        name, status, message = ln.split(" ", 2)
        assert status == "error" and message.startswith(f"{tmp_path / name}: cannot write ("), ln
        assert ".tmp-" not in message and "\n" not in message
    assert list(tmp_path.iterdir()) == []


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


def test_subdivide_to_obj_on_a_full_disk(tmp_path: Path) -> None:
    # Was: OSError [Errno 28] as a traceback.
    src = tmp_path / "in" / "cube.obj"
    src.parent.mkdir()
    v = [f"v {x} {y} {z}" for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    f = ["f 1 2 4 3", "f 5 7 8 6", "f 1 5 6 2", "f 3 4 8 7", "f 1 3 7 5", "f 2 6 8 4"]
    src.write_text("\n".join(v + f) + "\n")
    target = tmp_path / "m.obj"
    res = run(["subdivide", str(src), "-o", str(target), "--levels", "3"], 2000)
    _assert_failed_cleanly(res, target, tmp_path)


@requires_gl
@pytest.mark.parametrize("name", ["r.png", "t.gif", "t.mp4"])
def test_render_on_a_full_disk(tmp_path: Path, name: str) -> None:
    target = tmp_path / name
    args = ["render", "--model", "sphere", "--size", "48x32", "--msaa", "0", "-o", str(target)]
    if not name.endswith(".png"):
        args += ["--turntable", "2"]
    _assert_failed_cleanly(run(args, 300), target, tmp_path)
