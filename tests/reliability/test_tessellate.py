"""Issue 13, tessellation: impossible tolerances, huge control nets and budgets are refused
before any work in one line naming a value that works; nothing half-done is written."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom.nurbs_shapes import nurbs_sphere
from envshade.geom.tess_budget import estimate_triangles, plan, tolerance_floor
from envshade.io.surface_files import tessellate_file
from envshade.io.surface_json import read_surfaces

from ._tess_cli import envshade, refused

BUMP = {  # a biquadratic Bezier bump, bounding-box diagonal sqrt(3)
    "type": "bezier",
    "control_points": [
        [[0, 0, 0], [0, 0.5, 0.3], [0, 1, 0]],
        [[0.5, 0, 0.2], [0.5, 0.5, 1], [0.5, 1, 0.2]],
        [[1, 0, 0], [1, 0.5, 0.3], [1, 1, 0]],
    ],
}


def write(tmp_path: Path, surface: dict[str, object]) -> Path:
    p = tmp_path / "m.json"
    p.write_text(json.dumps({"surfaces": [surface]}))
    return p


def test_tol_below_the_floor_is_refused_naming_a_tol_that_works(tmp_path: Path) -> None:
    # Was: never ends.
    src, out = write(tmp_path, BUMP), tmp_path / "o.obj"
    line = refused(envshade("tessellate", str(src), "-o", str(out), "--tol", "1e-6"), out, "--tol")
    assert "below 1e-06 x the model's size (bounding-box diagonal 1.73)" in line
    works = float(re.search(r"--tol (\S+) works", line).group(1))
    srf = read_surfaces(src).surfaces[0].surface
    assert works >= tolerance_floor([srf]) == pytest.approx(1e-6 * np.sqrt(3))
    assert plan([srf], works) <= 5_000_000  # the named value passes every check


def test_max_angle_below_the_floor_is_refused(tmp_path: Path) -> None:
    # Was: never ends.
    src, out = write(tmp_path, BUMP), tmp_path / "o.obj"
    r = envshade("tessellate", str(src), "-o", str(out), "--max-angle", "1e-9")
    line = refused(r, out, "--max-angle 1e-09", "0.1 degrees")
    assert "use --max-angle 0.1 or more" in line


@pytest.mark.parametrize(
    ("weights", "words"),
    [
        # Was: std::bad_alloc. The surface-JSON reader refuses them, naming the JSON path (the
        # library's own check, for surfaces built in Python: the test below).
        ([[1, 1, 1], [1, 1e-300, 1], [1, 1, 1]], ["surfaces[0].weights", "(1, 1): 1e-300"]),
        ([[1e300, 1, 1], [1, 1, 1], [1, 1, 1]], ["surfaces[0].weights", "(0, 0): 1e+300"]),
    ],
)
def test_extreme_weights_are_refused(
    tmp_path: Path, weights: list[list[float]], words: list[str]
) -> None:
    src, out = write(tmp_path, dict(BUMP, weights=weights)), tmp_path / "o.obj"
    refused(envshade("tessellate", str(src), "-o", str(out)), out, *words)


def test_library_refuses_extreme_nets_built_in_python() -> None:
    from envshade.geom import NurbsSurface
    from envshade.geom.tess_budget import check_control_nets

    cp = np.array(BUMP["control_points"], float)
    knots = [0, 0, 0, 1, 1, 1]
    w = np.ones((3, 3))
    w[1, 1] = 1e-300
    with pytest.raises(EnvshadeError, match=r"surfaces\[0\] weights span"):
        check_control_nets([NurbsSurface(2, 2, knots, knots, cp, weights=w)])
    cp[1, 0, 0] = 1e308
    with pytest.raises(EnvshadeError, match=r"beyond \+-1e\+100.*\(1, 0, 0\)"):
        check_control_nets([NurbsSurface(2, 2, knots, knots, cp)])


def test_huge_control_points_are_refused_with_count_and_location(tmp_path: Path) -> None:
    # Was: a traceback (cKDTree overflow), after RuntimeWarnings.
    cp = np.array(BUMP["control_points"], float)
    cp[1, 0, 0], cp[2, 2, 1] = 1e308, -1e308
    src, out = write(tmp_path, dict(BUMP, control_points=cp.tolist())), tmp_path / "o.obj"
    refused(
        envshade("tessellate", str(src), "-o", str(out)),
        out,
        "surfaces[0].control_points",
        "(1, 0, 0): 1e+308",
    )


def test_triangle_budget_refuses_before_work_and_names_a_tol_that_fits(tmp_path: Path) -> None:
    src = write(tmp_path, BUMP)
    with pytest.raises(EnvshadeError) as exc:
        tessellate_file(src, 1e-4, max_triangles=1000)
    msg = str(exc.value)
    assert "--tol 0.0001 needs about" in msg
    assert "more than the budget of 1e+03 (--max-triangles)" in msg
    fits = float(re.search(r"--tol (\S+) fits", msg).group(1))
    srf = read_surfaces(src).surfaces[0].surface
    assert estimate_triangles([srf], fits) <= 1000 < estimate_triangles([srf], 1e-4)
    res, _, _ = tessellate_file(src, fits, max_triangles=1000)
    assert 0 < res.mesh.n_faces <= 1000 and res.chordal_error <= fits


def test_memory_budget_refuses_a_huge_tessellation(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ENVSHADE_MAX_MEMORY", "64M")
    with pytest.raises(EnvshadeError, match="more than the memory budget of 64.0 MiB") as exc:
        plan([nurbs_sphere()], 1e-5, max_triangles=10**9)
    fits = float(re.search(r"; tol (\S+) fits", str(exc.value)).group(1))
    assert estimate_triangles([nurbs_sphere()], fits) * 600 <= 64 * 2**20
    assert plan([nurbs_sphere()], fits, max_triangles=10**9) > 0


def test_tolerance_not_met_within_the_budget_exits_2_and_writes_nothing(tmp_path: Path) -> None:
    # The estimate (about 25,000 triangles at tol 1e-4) passes a budget of 30,000; the refiner
    # needs 32,768 and stops at the budget instead of reporting a missed tolerance and exit 0.
    src, out = write(tmp_path, BUMP), tmp_path / "o.obj"
    r = envshade(
        "tessellate", str(src), "-o", str(out), "--tol", "1e-4", "--max-triangles", "30000"
    )
    refused(r, out, "before meeting the tolerance")


@pytest.mark.parametrize(("budget", "angle"), [(1, None), (1000, 0.5), (100_000, 0.5)])
def test_every_budget_refusal_names_a_value_that_fits(budget: int, angle: float | None) -> None:
    from envshade.geom.tess_budget import CLI

    srf, tol = nurbs_sphere(), 1e-2
    ang = None if angle is None else np.radians(angle)
    with pytest.raises(EnvshadeError) as exc:
        plan([srf], tol, ang, budget, names=CLI)
    m = re.search(r"; --(tol|max-angle|max-triangles) (\S+) fits$", str(exc.value))
    assert m, str(exc.value)
    value = float(m.group(2))
    if m.group(1) == "tol":
        assert plan([srf], value, ang, budget) <= budget
    elif m.group(1) == "max-angle":
        assert plan([srf], tol, np.radians(value), budget) <= budget
    else:
        assert plan([srf], tol, ang, int(value)) <= value
