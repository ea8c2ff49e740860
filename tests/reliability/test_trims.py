"""Issue 13, trims: bad trim loops are refused in one line naming the surface, the loop and the
problem; valid ones (touching or crossing the domain edge included) never hang."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom.nurbs_shapes import bilinear_surface, nurbs_circle
from envshade.geom.trim import TrimLoop, TrimmedSurface, tessellate_all
from envshade.io.meshes import read_mesh
from envshade.io.surface_files import tessellate_file

from ._tess_cli import envshade, refused

SQUARE = {
    "type": "nurbs",
    "degree_u": 1,
    "degree_v": 1,
    "knots_u": [0, 0, 1, 1],
    "knots_v": [0, 0, 1, 1],
    "control_points": [[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0]]],
}
TRI = [[0.1, 0.1], [0.9, 0.1], [0.5, 0.9], [0.1, 0.1]]


def polyline(points: list[list[float]]) -> list[dict[str, Any]]:
    return [{"type": "polyline", "points": points}]


def circle(r: float, c: tuple[float, float]) -> list[dict[str, Any]]:
    crv = nurbs_circle(r, c)
    return [
        {
            "type": "nurbs",
            "degree": crv.degree,
            "knots": crv.knots.tolist(),
            "control_points": crv.control_points.tolist(),
            "weights": crv.weights.tolist(),
        }
    ]


def model(tmp_path: Path, *loops: list[dict[str, Any]], extra: int = 1) -> Path:
    """A file whose surface ``extra`` (after ``extra`` untrimmed ones) carries ``loops``."""
    surfaces = [SQUARE] * extra + [dict(SQUARE, trims=list(loops))]
    p = tmp_path / "m.json"
    p.write_text(json.dumps({"surfaces": surfaces}))
    return p


def mesh_area(path: Path) -> float:
    m = read_mesh(path)
    p = m.vertices[m.triangles()]
    return 0.5 * float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum())


BAD = [
    (
        "repeated point",
        [polyline([[0.1, 0.1], [0.9, 0.1], [0.9, 0.1], [0.5, 0.9], [0.1, 0.1]])],
        ["surfaces[1].trims[0]", "repeats the point (0.9, 0.1)"],
    ),
    (
        "crosses itself",
        [polyline([[0.1, 0.1], [0.9, 0.9], [0.9, 0.1], [0.1, 0.9], [0.1, 0.1]])],
        ["surfaces[1].trims[0]", "crosses or touches itself at (0.5, 0.5)"],
    ),
    (
        "appears twice",
        [polyline(TRI), polyline(TRI)],
        ["surfaces[1].trims", "loop 1 duplicates loop 0"],
    ),
    (
        "outside the domain",  # was a QhullError traceback
        [polyline([[2, 2], [3, 2], [3, 3], [2, 3], [2, 2]])],
        ["surfaces[1].trims", "loop 0 lies outside the domain [0, 1] x [0, 1]"],
    ),
    (
        "loops cross",
        [circle(0.3, (0.4, 0.5)), circle(0.3, (0.6, 0.5))],
        ["surfaces[1].trims", "loops 0 and 1 cross or touch at"],
    ),
    (
        "hole running counter-clockwise",
        [circle(0.4, (0.5, 0.5)), circle(0.1, (0.5, 0.5))],
        ["surfaces[1].trims", "loop 1 lies inside outer loop 0, so it is a hole", "clockwise"],
    ),
    (
        "lone clockwise loop",  # was an empty OBJ with a bare `f` line
        [polyline(TRI[::-1])],
        ["surfaces[1].trims", "loop 0 runs clockwise (a hole) but lies inside no other loop"],
    ),
    (
        "open",
        [polyline([[0.1, 0.1], [0.9, 0.1], [0.5, 0.9]])],
        ["surfaces[1].trims[0]", "trim loop is open"],
    ),
]


#: Run through the command line (the rest in-process through the same reader and tessellator,
#: whose message is the line the command prints).
CLI_CASES = {"repeated point", "outside the domain", "lone clockwise loop"}


@pytest.mark.parametrize(("name", "loops", "words"), BAD, ids=[b[0] for b in BAD])
def test_bad_loops_one_line_exit_2_nothing_written(
    tmp_path: Path, name: str, loops: list[Any], words: list[str]
) -> None:
    src = model(tmp_path, *loops)
    out = tmp_path / "out.obj"
    if name in CLI_CASES:
        refused(envshade("tessellate", str(src), "-o", str(out)), out, "m.json", *words)
        return
    with pytest.raises(EnvshadeError) as exc:
        tessellate_file(src)
    msg = str(exc.value)
    assert "\n" not in msg and "m.json" in msg
    for w in words:
        assert w in msg, (w, msg)


def test_loop_crossing_the_domain_edge_is_clipped(tmp_path: Path) -> None:
    # Was a hang growing to several GB. The polygon [-0.2, 0.8] x [0.2, 0.8] keeps [0, 0.8] x
    # [0.2, 0.8] of the unit square (exactly, the plane being its own parameter space).
    out = tmp_path / "out.obj"
    loop = polyline([[-0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [-0.2, 0.8], [-0.2, 0.2]])
    r = envshade("tessellate", str(model(tmp_path, loop, extra=0)), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert mesh_area(out) == pytest.approx(0.48, abs=1e-12)
    v = read_mesh(out).vertices
    assert v[:, 0].min() == 0.0 and v[:, 0].max() == pytest.approx(0.8, abs=1e-15)


@pytest.mark.parametrize(
    ("c", "expected"),
    [
        # circle r = 0.3 about (0.1, 0.5): all but the circular segment beyond u = 0
        ((0.1, 0.5), np.pi * 0.09 - (0.09 * np.arccos(1 / 3) - 0.1 * np.sqrt(0.08))),
        ((0.0, 0.0), np.pi * 0.09 / 4),  # a quarter disc in the corner
    ],
)
def test_circle_crossing_the_edge_keeps_the_part_inside(
    c: tuple[float, float], expected: float
) -> None:
    sq = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))
    tol = 1e-4
    res = tessellate_all([TrimmedSurface(sq, (TrimLoop([nurbs_circle(0.3, c)]),))], tol)
    m = res.mesh
    p = m.vertices[m.triangles()]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    # Inscribed boundary within tol of the arc: short by at most arc length x tol.
    assert expected - 2 * np.pi * 0.3 * tol <= area <= expected + 1e-12
    assert m.vertices[:, :2].min() >= 0.0
    assert np.linalg.norm(m.vertices[:, :2] - c, axis=1).max() <= 0.3 + 1e-12


@pytest.mark.parametrize(
    "loop",
    [
        [[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]],  # the domain's own edge
        [[0, 0.2], [0.6, 0.2], [0.6, 0.8], [0, 0.8], [0, 0.2]],  # one side on u = 0
        [[0.5, 0], [1, 0.5], [0.5, 1], [0, 0.5], [0.5, 0]],  # corners touch all four edges
    ],
    ids=["domain edge", "side on the edge", "touching at points"],
)
def test_loops_touching_the_domain_edge(tmp_path: Path, loop: list[list[float]]) -> None:
    res, _, _ = tessellate_file(model(tmp_path, polyline(loop), extra=0))
    xy = np.array(loop[:-1], float)
    x, y = xy[:, 0], xy[:, 1]
    area = 0.5 * abs(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    p = res.mesh.vertices[res.mesh.triangles()]
    got = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert got == pytest.approx(area, abs=1e-12)
    assert res.chordal_error <= 1e-12


def test_library_refuses_bad_loops_as_envshade_errors() -> None:
    sq = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))
    with pytest.raises(EnvshadeError, match="crosses or touches itself"):
        TrimLoop([np.array([[0.1, 0.1], [0.9, 0.9], [0.9, 0.1], [0.1, 0.9], [0.1, 0.1]])])
    with pytest.raises(EnvshadeError, match="3 non-finite values in trim polyline 0"):
        TrimLoop([np.array([[0.1, np.nan], [0.9, np.inf], [np.nan, 0.9], [0.1, 0.1]])])
    loop = TrimLoop([nurbs_circle(0.2, (0.5, 0.5))])
    with pytest.raises(EnvshadeError, match="loop 1 duplicates loop 0"):
        TrimmedSurface(sq, (loop, loop.__class__([nurbs_circle(0.2, (0.5, 0.5)).reverse()])))
    with pytest.raises(TypeError, match="trim loop 0 must be a TrimLoop"):
        TrimmedSurface(sq, (np.zeros((3, 2)),))  # type: ignore[arg-type]
