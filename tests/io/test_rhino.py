"""Rhino .3dm import through rhino3dm (the optional 'rhino' extra, installed for tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import rhino3dm as rh  # the optional 'rhino' extra is part of the test extra

from envshade.errors import EnvshadeError
from envshade.geom.trim import tessellate_trimmed
from envshade.io.rhino import read_3dm


def _xyz(p: object) -> tuple[float, float, float]:
    return (p.X, p.Y, p.Z)  # type: ignore[attr-defined]


def test_import_surfaces_breps_and_curves(tmp_path: Path) -> None:
    f = rh.File3dm()
    sph = rh.NurbsSurface.CreateFromSphere(rh.Sphere(rh.Point3d(0, 0, 0), 1.0))
    f.Objects.AddSurface(sph)
    circ = rh.Circle(rh.Point3d(0.5, 0.5, 0.0), 0.4).ToNurbsCurve()
    f.Objects.AddBrep(rh.Brep.CreateTrimmedPlane(rh.Plane.WorldXY(), circ))
    f.Objects.AddBrep(rh.Brep.CreateFromSphere(rh.Sphere(rh.Point3d(3, 0, 0), 1.0)))
    f.Objects.AddCurve(circ)
    path = tmp_path / "model.3dm"
    assert f.Write(str(path), 7)
    m = read_3dm(path)
    assert len(m.surfaces) == 3 and len(m.curves) == 1
    # The NURBS surface agrees with Rhino's own evaluator.
    s0 = m.surfaces[0].surface
    (a0, a1), (b0, b1) = s0.domain
    u, v = np.linspace(a0, a1, 9), np.linspace(b0, b1, 9)
    ref = np.array([_xyz(sph.PointAt(x, y)) for x, y in zip(u, v, strict=True)])
    np.testing.assert_allclose(s0.evaluate(u, v), ref, atol=1e-14)
    assert m.surfaces[0].loops == ()
    # The trimmed plane: one loop, the circle; tessellates to the disc.
    tp = m.surfaces[1]
    assert len(tp.loops) == 1
    res = tessellate_trimmed(tp, 1e-4)
    p = res.mesh.vertices[res.mesh.triangles()]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert abs(area - np.pi * 0.16) <= 2 * np.pi * 0.4 * 1e-4
    # A sphere Brep face is untrimmed (its loop runs along the domain boundary).
    sp = m.surfaces[2]
    assert sp.loops == ()
    g = np.linspace(0, 1, 7)
    (a0, a1), (b0, b1) = sp.surface.domain
    pts = sp.surface.evaluate_grid(a0 + g * (a1 - a0), b0 + g * (b1 - b0))
    np.testing.assert_allclose(np.linalg.norm(pts - [3, 0, 0], axis=-1), 1.0, atol=1e-14)
    c = m.curves[0]
    q = c.evaluate(np.linspace(*c.domain, 50))
    np.testing.assert_allclose(np.linalg.norm(q - [0.5, 0.5, 0], axis=1), 0.4, atol=1e-14)


def test_bad_3dm(tmp_path: Path) -> None:
    p = tmp_path / "junk.3dm"
    p.write_bytes(b"not a rhino file")
    with pytest.raises(EnvshadeError, match="not a readable Rhino .3dm file"):
        read_3dm(p)
    with pytest.raises(EnvshadeError, match="no such file"):
        read_3dm(tmp_path / "missing.3dm")


def test_capped_cylinder_brep_area_and_orientation(tmp_path: Path) -> None:
    from envshade.geom.trim import tessellate_all

    f = rh.File3dm()
    cyl = rh.Cylinder(rh.Circle(rh.Point3d(0, 0, 0), 1.0), 2.0)
    f.Objects.AddBrep(rh.Brep.CreateFromCylinder(cyl, True, True))
    path = tmp_path / "cyl.3dm"
    assert f.Write(str(path), 7)
    m = read_3dm(path)
    assert sorted(len(s.loops) for s in m.surfaces) == [0, 1, 1]  # side, two trimmed caps
    tol = 1e-3
    res = tessellate_all(m.surfaces, tol)
    p = res.mesh.vertices[res.mesh.triangles()]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    exact = 2 * np.pi * 1.0 * 2.0 + 2 * np.pi
    assert abs(area - exact) <= tol * (2 * 2 * np.pi + 2 * 2 * np.pi)  # perimeters x tol
    # Faces reversed in the Brep are flipped on import: every normal points out of the solid.
    out = np.einsum("tx,tx->t", res.mesh.face_normals(), p.mean(axis=1) - [0.0, 0.0, 1.0])
    assert np.all(out > 0)
