"""``envshade tessellate --export``: the teapot's NURBS model to .3dm (rhino3dm) and .json."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import rhino3dm

from envshade.geom.nurbs import NurbsCurve
from envshade.geom.nurbs_shapes import bilinear_surface, nurbs_circle, nurbs_sphere, teapot_nurbs
from envshade.geom.trim import TrimLoop, TrimmedSurface
from envshade.io.rhino import read_3dm, write_3dm
from envshade.io.surface_json import read_surfaces, write_surfaces


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "envshade.cli", *args], capture_output=True,
                          text=True, check=False, cwd=cwd)  # fmt: skip


def test_teapot_export_3dm_and_json(tmp_path: Path) -> None:
    out = tmp_path / "teapot.obj"
    r = run("tessellate", "teapot", "-o", str(out), "--tol", "0.02", "--export", "3dm",
            cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    j = tmp_path / "model.json"
    r = run("tessellate", "teapot", "-o", str(out), "--tol", "0.02", "--export", str(j),
            cwd=tmp_path)  # fmt: skip
    assert r.returncode == 0, r.stderr
    ref = teapot_nurbs()
    g = np.linspace(0.0, 1.0, 9)
    for model in (read_3dm(tmp_path / "teapot.3dm"), read_surfaces(j)):
        assert len(model.surfaces) == 32
        for a, b in zip(model.surfaces, ref, strict=True):
            assert a.surface.degree_u == 3 and not a.loops
            np.testing.assert_allclose(a.surface.evaluate_grid(g, g), b.evaluate_grid(g, g),
                                       atol=1e-12)  # fmt: skip
    # rhino3dm itself sees 32 bicubic NURBS surfaces with the patches' corners
    f = rhino3dm.File3dm.Read(str(tmp_path / "teapot.3dm"))
    assert len(f.Objects) == 32
    s0 = f.Objects[0].Geometry
    assert s0.OrderU == 4 and s0.OrderV == 4
    pt = s0.PointAt(0.0, 0.0)
    np.testing.assert_allclose([pt.X, pt.Y, pt.Z], ref[0].evaluate([0.0], [0.0])[0], atol=1e-12)


def test_rational_round_trip_and_curves(tmp_path: Path) -> None:
    sph = nurbs_sphere(2.0)
    circ = nurbs_circle(1.5, (0.0, 0.0))
    lifted = np.c_[circ.control_points, np.ones(circ.n_control)]  # in the plane z = 1
    circ3 = NurbsCurve(circ.degree, circ.knots, lifted, circ.weights)
    p = write_3dm(tmp_path / "m.3dm", [sph], [circ3])
    m = read_3dm(p)
    g = np.linspace(0.0, 1.0, 7)
    u0, u1 = sph.domain[0]
    v0, v1 = sph.domain[1]
    us, vs = u0 + g * (u1 - u0), v0 + g * (v1 - v0)
    np.testing.assert_allclose(m.surfaces[0].surface.evaluate_grid(us, vs),
                               sph.evaluate_grid(us, vs), atol=1e-12)  # fmt: skip
    t = np.linspace(*circ3.domain, 11)
    np.testing.assert_allclose(m.curves[0].evaluate(t), circ3.evaluate(t), atol=1e-12)


def test_export_refusals_write_nothing(tmp_path: Path) -> None:
    sq = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))
    holed = TrimmedSurface(sq, (TrimLoop([nurbs_circle(0.3, (0.5, 0.5))]),))
    src = write_surfaces(tmp_path / "m.json", [holed])
    before = sorted(tmp_path.iterdir())
    for exp, msg in (("3dm", "trimmed"), ("x.stl", "use a .3dm or .json")):
        r = run("tessellate", str(src), "-o", str(tmp_path / "m.obj"), "--export", exp)
        assert r.returncode == 2 and msg in r.stderr, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
        assert sorted(tmp_path.iterdir()) == before
