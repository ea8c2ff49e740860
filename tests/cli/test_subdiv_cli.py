import json
import subprocess
import sys

import numpy as np
import pytest

CUBE = """v -1 -1 -1
v -1 -1 1
v -1 1 -1
v -1 1 1
v 1 -1 -1
v 1 -1 1
v 1 1 -1
v 1 1 1
f 1 2 4 3
f 5 7 8 6
f 1 5 6 2
f 3 4 8 7
f 1 3 7 5
f 2 6 8 4
t crease 2/1/0 0 1 10
"""


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "envshade.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_subdivide_and_check(tmp_path) -> None:
    src = tmp_path / "cube.obj"
    src.write_text(CUBE)
    out = tmp_path / "cube2.obj"
    r = run("subdivide", str(src), "-o", str(out), "--levels", "2", "--limit")
    assert r.returncode == 0, r.stderr
    assert "6 faces -> 96 faces" in r.stdout
    r = run("check", str(out), "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["watertight"] is True and d["euler"] == 2 and d["self_intersections"] == 0
    for key in ("boundary_loops", "nonmanifold_edges", "components"):
        assert key in d
    tri = tmp_path / "tri.obj"
    r = run("subdivide", str(src), "-o", str(tri), "--crease-angle", "30", "--levels", "1")
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize(
    ("text", "scheme", "message"),
    [
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
            "catmull-clark",
            "non-manifold edge (0, 1)",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 3 4\n",
            "loop",
            "inconsistent orientation at edge (1, 2)",
        ),
        (CUBE, "loop", "Loop subdivision needs triangles"),
    ],
)
def test_bad_input_one_line_exit_2_nothing_written(tmp_path, text, scheme, message) -> None:
    src = tmp_path / "bad.obj"
    src.write_text(text)
    out = tmp_path / "out.obj"
    r = run("subdivide", str(src), "-o", str(out), "--scheme", scheme)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "bad.obj" in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [src]


def test_check_teapot_text() -> None:
    r = run("check", "teapot", "--n", "4")
    assert r.returncode == 0, r.stderr
    assert "watertight: no" in r.stdout and "spout opening" in r.stdout
    assert "lid gap" in r.stdout and "handle penetrates body" in r.stdout


def test_obj_tags_change_the_result(tmp_path) -> None:
    from envshade.io.meshes import read_obj

    src = tmp_path / "cube.obj"
    src.write_text(CUBE)
    plain = tmp_path / "plain.obj"
    plain.write_text(CUBE.split("t crease")[0])
    a, b = tmp_path / "a.obj", tmp_path / "b.obj"
    assert run("subdivide", str(src), "-o", str(a), "--levels", "1").returncode == 0
    assert run("subdivide", str(plain), "-o", str(b), "--levels", "1").returncode == 0
    va, vb = read_obj(a).vertices, read_obj(b).vertices
    # the creased edge (vertices 0-1, OBJ's 1-2) has its edge point at the midpoint (-1, -1, 0)
    mid = [-1.0, -1.0, 0.0]
    assert np.isclose(va, mid).all(axis=1).any()
    assert not np.isclose(vb, mid).all(axis=1).any()
