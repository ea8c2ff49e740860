"""``envshade tessellate``: counts and achieved error printed, bad input -> one line, exit 2."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envshade.geom.nurbs_shapes import bilinear_surface, nurbs_circle, nurbs_sphere
from envshade.geom.trim import TrimLoop, TrimmedSurface
from envshade.io.meshes import read_mesh
from envshade.io.surface_json import write_surfaces


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "envshade.cli", *args], capture_output=True, text=True, check=False
    )


def test_tessellate_json_to_obj_and_ply(tmp_path: Path) -> None:
    sq = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))
    src = write_surfaces(
        tmp_path / "m.json",
        [nurbs_sphere(), TrimmedSurface(sq, (TrimLoop([nurbs_circle(0.3, (0.5, 0.5))]),))],
    )
    out = tmp_path / "m.obj"
    r = run("tessellate", str(src), "-o", str(out), "--tol", "0.002", "--max-angle", "15")
    assert r.returncode == 0, r.stderr
    m = re.search(r"(\d+) vertices, (\d+) triangles", r.stdout)
    assert m
    err = float(re.search(r"chordal error (\S+) \(tol 0.002\)", r.stdout).group(1))
    assert 0 < err <= 0.002
    mesh = read_mesh(out)
    assert mesh.n_vertices == int(m.group(1)) and mesh.n_faces == int(m.group(2))
    assert mesh.is_triangles
    ply = tmp_path / "m.ply"
    assert run("tessellate", str(src), "-o", str(ply)).returncode == 0
    assert read_mesh(ply).n_faces > 0


def _bad_docs() -> list[tuple[str, str, str]]:
    good = {
        "type": "nurbs",
        "degree_u": 1,
        "degree_v": 1,
        "knots_u": [0, 0, 1, 1],
        "knots_v": [0, 0, 1, 1],
        "control_points": [[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0]]],
    }
    dec = dict(good, knots_u=[0, 0.5, 0.2, 1])
    dec["degree_u"] = 1
    zero = dict(good, weights=[[1, 1], [1, 0]])
    opn = dict(good, trims=[[{"type": "polyline", "points": [[0.1, 0.1], [0.9, 0.1], [0.5, 0.9]]}]])
    return [
        ("malformed", '{"surfaces": [}', "malformed JSON at line 1"),
        (
            "decreasing",
            json.dumps({"surfaces": [dec]}),
            "surfaces[0].knots_u: must be non-decreasing",
        ),
        ("zero", json.dumps({"surfaces": [zero]}), "surfaces[0].weights[1,1]=0"),
        ("open", json.dumps({"surfaces": [opn]}), "surfaces[0].trims[0]: trim loop is open"),
    ]


@pytest.mark.parametrize(("name", "text", "message"), _bad_docs())
def test_bad_input_one_line_exit_2_no_output(
    tmp_path: Path, name: str, text: str, message: str
) -> None:
    src = tmp_path / f"{name}.json"
    src.write_text(text)
    out = tmp_path / "out.obj"
    r = run("tessellate", str(src), "-o", str(out))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(src) in lines[0]
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [src.name]


def test_bad_options(tmp_path: Path) -> None:
    src = write_surfaces(tmp_path / "s.json", [nurbs_sphere()])
    for args, msg in (
        (["--tol", "-1"], "--tol must be a positive number"),
        (["--max-angle", "0"], "--max-angle must lie in (0, 180)"),
    ):
        r = run("tessellate", str(src), "-o", str(tmp_path / "o.obj"), *args)
        assert r.returncode == 2 and msg in r.stderr
    r = run("tessellate", str(src), "-o", str(tmp_path / "o.stl"))
    assert r.returncode == 2 and "unsupported mesh format .stl" in r.stderr
    r = run("tessellate", str(tmp_path / "s.txt"), "-o", str(tmp_path / "o.obj"))
    assert r.returncode == 2 and "unsupported surface format .txt" in r.stderr
    r = run("tessellate", str(tmp_path / "missing.json"), "-o", str(tmp_path / "o.obj"))
    assert r.returncode == 2 and "missing.json" in r.stderr
    assert not (tmp_path / "o.obj").exists()
    assert np.isfinite(1.0)


def test_tessellate_3dm(tmp_path: Path) -> None:
    import rhino3dm as rh

    f = rh.File3dm()
    circ = rh.Circle(rh.Point3d(0.0, 0.0, 0.0), 0.5).ToNurbsCurve()
    f.Objects.AddBrep(rh.Brep.CreateTrimmedPlane(rh.Plane.WorldXY(), circ))
    src = tmp_path / "disc.3dm"
    assert f.Write(str(src), 7)
    out = tmp_path / "disc.ply"
    r = run("tessellate", str(src), "-o", str(out), "--tol", "1e-4")
    assert r.returncode == 0, r.stderr
    mesh = read_mesh(out)
    p = mesh.vertices[mesh.triangles()]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert abs(area - np.pi * 0.25) <= 2 * np.pi * 0.5 * 1e-4
    bad = tmp_path / "bad.3dm"
    bad.write_text("nope")
    r = run("tessellate", str(bad), "-o", str(tmp_path / "x.obj"))
    assert r.returncode == 2 and "not a readable Rhino .3dm file" in r.stderr


def test_max_triangles_bounds_the_mesh(tmp_path: Path) -> None:
    src = write_surfaces(tmp_path / "s.json", [nurbs_sphere()])
    out = tmp_path / "s.obj"
    r = run("tessellate", str(src), "-o", str(out), "--tol", "0.01", "--max-triangles", "20000")
    assert r.returncode == 0, r.stderr
    assert 0 < read_mesh(out).n_faces <= 20000
    out.unlink()
    r = run("tessellate", str(src), "-o", str(out), "--tol", "0.01", "--max-triangles", "500")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "(--max-triangles); --tol" in r.stderr and "fits" in r.stderr
    assert not out.exists()
