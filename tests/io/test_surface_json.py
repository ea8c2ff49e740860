"""Surface JSON: round trip and one clear line naming the field for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom.nurbs_shapes import bilinear_surface, nurbs_circle, nurbs_sphere
from envshade.geom.trim import TrimLoop, TrimmedSurface
from envshade.io.surface_json import read_surfaces, write_surfaces


def test_round_trip_is_exact(tmp_path: Path) -> None:
    sq = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))
    loops = (
        TrimLoop([nurbs_circle(0.4, (0.5, 0.5))]),
        TrimLoop([np.array([[0.4, 0.4], [0.4, 0.6], [0.6, 0.6], [0.4, 0.4]])]),
    )
    sph = nurbs_sphere(1.5)
    path = write_surfaces(tmp_path / "m.json", [TrimmedSurface(sq, loops), sph], [nurbs_circle()])
    m = read_surfaces(path)
    assert len(m.surfaces) == 2 and len(m.curves) == 1
    s = m.surfaces[1].surface
    np.testing.assert_array_equal(s.control_points, sph.control_points)
    np.testing.assert_array_equal(s.weights, sph.weights)
    np.testing.assert_array_equal(s.knots_u, sph.knots_u)
    assert len(m.surfaces[0].loops) == 2
    t = np.linspace(0, 1, 11)
    np.testing.assert_array_equal(s.evaluate_grid(t, t), sph.evaluate_grid(t, t))
    doc = json.loads(path.read_text())
    assert doc["format"] == "envshade-surfaces" and doc["version"] == 1
    assert doc["surfaces"][0]["trims"][1][0]["type"] == "polyline"


def test_bezier_patches_and_defaults(tmp_path: Path) -> None:
    doc = {
        "surfaces": [
            {"type": "bezier", "control_points": [[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 1]]]}
        ]
    }
    p = tmp_path / "b.json"
    p.write_text(json.dumps(doc))
    s = read_surfaces(p).surfaces[0].surface
    np.testing.assert_allclose(s.evaluate([0.5], [0.5]), [[0.5, 0.5, 0.25]])


GOOD = {
    "type": "nurbs",
    "degree_u": 1,
    "degree_v": 1,
    "knots_u": [0, 0, 1, 1],
    "knots_v": [0, 0, 1, 1],
    "control_points": [[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0]]],
}


def _with(**kw: object) -> dict:
    d = json.loads(json.dumps(GOOD))
    d.update(kw)
    return {"surfaces": [d]}


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ('{"surfaces": [', "malformed JSON at line 1 column 15"),
        (_with(knots_u=[0, 0, 1, 0.5]), "surfaces[0].knots_u: must be non-decreasing"),
        (_with(weights=[[1, 1], [0, 1]]), "surfaces[0].weights[1,0]=0: weights must be positive"),
        (_with(knots_v=[0, 0, 1]), "surfaces[0].knots_v: length 3"),
        (_with(degree_u="one"), "surfaces[0].degree_u: must be an integer"),
        (_with(control_points=[[1, 2], [3]]), "surfaces[0].control_points: must be"),
        ({"surfaces": [{"type": "nurbs"}]}, "surfaces[0]: missing field 'degree_u'"),
        ({"surfaces": [{"type": "subd"}]}, "surfaces[0].type: unknown surface type 'subd'"),
        ({"surfaces": []}, "no surfaces and no curves"),
        ({"format": "x"}, "format: must be 'envshade-surfaces'"),
        (
            _with(trims=[[{"type": "polyline", "points": [[0.2, 0.2], [0.8, 0.2], [0.5, 0.7]]}]]),
            "surfaces[0].trims[0]: trim loop is open",
        ),
        (
            _with(
                trims=[
                    [
                        {
                            "type": "nurbs",
                            "degree": 1,
                            "knots": [0, 0, 1, 1],
                            "control_points": [[0, 0], [1, 1]],
                            "weights": [1, -1],
                        }
                    ]
                ]
            ),
            "surfaces[0].trims[0][0].weights[1]=-1: weights must be positive",
        ),  # fmt: skip
        (
            {
                "curves": [
                    {"degree": 2, "knots": [0, 0, 0, 1, 1, 1], "control_points": [[0, 0], [1, 0]]}
                ]
            },
            "curves[0].control_points: degree 2 needs at least 3",
        ),  # fmt: skip
    ],
)
def test_bad_input_names_the_field(tmp_path: Path, doc: object, message: str) -> None:
    p = tmp_path / "bad.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(EnvshadeError) as exc:
        read_surfaces(p)
    text = str(exc.value)
    assert text.startswith(f"{p}: ")
    assert message in text
    assert "\n" not in text


def test_write_is_atomic(tmp_path: Path) -> None:
    target = tmp_path / "out.json"

    with pytest.raises(AttributeError):
        write_surfaces(target, [object()])  # type: ignore[list-item]
    assert not target.exists() and not list(tmp_path.iterdir())


def test_the_documented_example_reads_and_tessellates(tmp_path: Path) -> None:
    from envshade.geom.trim import tessellate_all

    doc = Path(__file__).resolve().parents[2] / "docs" / "surface-json.md"
    text = doc.read_text().split("```json", 1)[1].split("```", 1)[0]
    p = tmp_path / "example.json"
    p.write_text(text)
    m = read_surfaces(p)
    ts = m.surfaces[0]
    assert [lp.is_outer for lp in ts.loops] == [True, False]
    res = tessellate_all(m.surfaces, 1e-3)
    tri = res.mesh.vertices[res.mesh.triangles()]
    area = (
        0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    )
    assert abs(area - (np.pi * 0.16 - 0.04)) < 2 * np.pi * 0.4 * 1e-3 + 0.8 * 1e-3
