"""Trim loops and trimmed tessellation: areas, boundaries on the trim curves, quality."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom.nurbs import NurbsCurve
from envshade.geom.nurbs_shapes import bilinear_surface, nurbs_arc, nurbs_circle, nurbs_sphere
from envshade.geom.trim import (
    TrimLoop,
    TrimmedSurface,
    min_angles,
    tessellate_all,
    tessellate_trimmed,
    winding_numbers,
)

SQUARE = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))
C = np.array([0.5, 0.5])


def mesh_area(mesh) -> float:
    p = mesh.vertices[mesh.triangles()]
    return 0.5 * float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum())


def boundary_vertices(tri: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    u, c = np.unique(e, axis=0, return_counts=True)
    assert c.max() <= 2
    return np.unique(u[c == 1])


@pytest.mark.parametrize(("r", "tol"), [(0.3, 1e-3), (0.45, 1e-4)])
def test_disc_trim_area_boundary_and_quality(r: float, tol: float) -> None:
    loop = TrimLoop([nurbs_circle(r, C)])
    assert loop.is_outer
    res = tessellate_trimmed(TrimmedSurface(SQUARE, (loop,)), tol)
    m = res.mesh
    # Stated bound: the boundary is inscribed with 3-D chord error <= tol, so the area is short
    # by less than perimeter * tol.
    assert abs(mesh_area(m) - np.pi * r * r) <= 2 * np.pi * r * tol
    assert mesh_area(m) < np.pi * r * r
    bv = boundary_vertices(m.triangles())
    rad = np.linalg.norm(m.vertices[bv, :2] - C, axis=1)
    assert np.abs(rad - r).max() < 1e-14  # on the circle: no stair-steps
    assert len(bv) >= 16
    # Minimum angle (the plane is its own parameter space here): >= 20 degrees.
    ang = min_angles(m.vertices[m.triangles()])
    assert ang.min() >= np.radians(20.0) - 1e-9
    # Normals, uvs, orientation (+z = S_u x S_v).
    np.testing.assert_allclose(m.normals, np.tile([0.0, 0.0, 1.0], (m.n_vertices, 1)), atol=1e-12)
    np.testing.assert_allclose(m.uvs, m.vertices[:, :2], atol=1e-15)
    assert np.all(m.face_normals()[:, 2] > 0.999)


def test_a_hole_reduces_the_area_by_its_own() -> None:
    tol = 2e-4
    outer = TrimLoop([nurbs_circle(0.4, C)])
    hole = TrimLoop([nurbs_circle(0.15, C + [0.05, -0.02]).reverse()])
    assert not hole.is_outer
    a1 = mesh_area(tessellate_trimmed(TrimmedSurface(SQUARE, (outer,)), tol).mesh)
    res = tessellate_trimmed(TrimmedSurface(SQUARE, (outer, hole)), tol)
    a2 = mesh_area(res.mesh)
    assert abs((a1 - a2) - np.pi * 0.15**2) <= 2 * np.pi * (0.4 + 0.15) * tol
    bv = boundary_vertices(res.mesh.triangles())
    p = res.mesh.vertices[bv, :2]
    d_out = np.abs(np.linalg.norm(p - C, axis=1) - 0.4)
    d_in = np.abs(np.linalg.norm(p - C - [0.05, -0.02], axis=1) - 0.15)
    assert np.minimum(d_out, d_in).max() < 1e-14
    assert (d_in < 1e-14).sum() >= 8


def test_point_in_region_queries() -> None:
    outer = TrimLoop([nurbs_circle(0.4, C)])
    hole = TrimLoop([np.array([[0.4, 0.4], [0.4, 0.6], [0.6, 0.6], [0.6, 0.4], [0.4, 0.4]])])
    assert not hole.is_outer
    ts = TrimmedSurface(SQUARE, (outer, hole))
    u = np.array([0.5, 0.25, 0.05, 0.85, 0.5, 0.61])
    v = np.array([0.5, 0.5, 0.05, 0.5, 0.2, 0.5])
    np.testing.assert_array_equal(ts.contains(u, v), [False, True, False, True, True, True])
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    np.testing.assert_array_equal(winding_numbers([[0.5, 0.5], [2, 2]], [sq]), [1, 0])
    np.testing.assert_array_equal(winding_numbers([[0.5, 0.5]], [sq[::-1]]), [-1])


def test_loops_of_several_pieces_and_polylines_on_a_sphere() -> None:
    # Outer loop: an arc plus a straight polyline closing it, on the sphere's parameter plane.
    arc = nurbs_arc(0.2, 0.0, np.pi, center=(0.35, 0.45))
    chord = np.array([[0.15, 0.45], [0.55, 0.45]])
    loop = TrimLoop([arc, chord])
    srf = nurbs_sphere()
    tol = 2e-3
    res = tessellate_trimmed(TrimmedSurface(srf, (loop,)), tol)
    m = res.mesh
    assert res.chordal_error <= tol
    # Independent dense check of the chordal error on every triangle.
    tri = m.triangles()
    k = 10
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    msk = i + j <= k
    bc = np.stack([1 - (i[msk] + j[msk]) / k, i[msk] / k, j[msk] / k], -1)
    uv = np.einsum("mc,tcx->tmx", bc, m.uvs[tri]).reshape(-1, 2)
    lin = np.einsum("mc,tcx->tmx", bc, m.vertices[tri]).reshape(-1, 3)
    assert np.linalg.norm(srf.evaluate(uv[:, 0], uv[:, 1]) - lin, axis=1).max() <= tol
    # All vertices on the unit sphere; boundary uvs on the arc or on the chord.
    np.testing.assert_allclose(np.linalg.norm(m.vertices, axis=1), 1.0, atol=1e-14)
    buv = m.uvs[boundary_vertices(tri)]
    on_arc = np.abs(np.linalg.norm(buv - [0.35, 0.45], axis=1) - 0.2) < 1e-14
    on_chord = np.abs(buv[:, 1] - 0.45) < 1e-15
    assert np.all(on_arc | on_chord)
    # Outward normals (the sphere's S_u x S_v points out).
    assert np.all(np.einsum("nx,nx->n", m.normals, m.vertices) > 0.999)
    assert np.all(np.einsum("tx,tx->t", m.face_normals(), m.vertices[tri].mean(1)) > 0)


def test_tessellate_all_merges_trimmed_and_untrimmed() -> None:
    loop = TrimLoop([nurbs_circle(0.3, C)])
    other = bilinear_surface((2, 0, 0), (3, 0, 0), (2, 1, 0), (3, 1, 0))
    res = tessellate_all([TrimmedSurface(SQUARE, (loop,)), other], 1e-3)
    assert abs(mesh_area(res.mesh) - (np.pi * 0.09 + 1.0)) < 2e-3


def test_bad_trim_loops() -> None:
    with pytest.raises(EnvshadeError, match="trim loop is open"):
        TrimLoop([nurbs_arc(0.2, 0.0, 3.0, center=(0.5, 0.5))])
    with pytest.raises(EnvshadeError, match="trim loop is open: piece 0 ends"):
        TrimLoop([np.array([[0, 0], [1, 0]]), np.array([[1, 0.1], [0, 0]])])
    with pytest.raises(EnvshadeError, match="must be 2-D"):
        TrimLoop([nurbs_circle(0.2, (0.5, 0.5, 0.0))])
    with pytest.raises(EnvshadeError, match="encloses no area"):
        TrimLoop([np.array([[0, 0], [1, 0], [0, 0]])])
    assert isinstance(nurbs_circle(0.2, C), NurbsCurve)


def test_trimmed_normal_angle_bound() -> None:
    srf = nurbs_sphere()
    loop = TrimLoop([nurbs_circle(0.25, (0.5, 0.5))])
    lim = np.radians(8.0)
    res = tessellate_trimmed(TrimmedSurface(srf, (loop,)), 0.05, max_angle=lim)
    assert res.max_normal_angle <= lim
    n = res.mesh.normals[res.mesh.triangles()]
    for a, b in ((0, 1), (1, 2), (2, 0)):
        c = np.einsum("tx,tx->t", n[:, a], n[:, b])
        assert np.arccos(np.clip(c, -1, 1)).max() <= lim + 1e-9
    assert res.chordal_error <= 0.05


def test_island_in_a_hole_and_loops_crossing_the_domain_edge() -> None:
    from envshade.geom.trim import clip_to_domain
    from envshade.geom.trim_loops import crosses_domain, region_fraction

    outer = TrimLoop([nurbs_circle(0.45, C)])
    hole = TrimLoop([nurbs_circle(0.3, C).reverse()])
    island = TrimLoop([nurbs_circle(0.1, C)])
    ts = TrimmedSurface(SQUARE, (outer, hole, island))
    assert not crosses_domain(ts)
    res = tessellate_all([ts], 1e-4)
    want = np.pi * (0.45**2 - 0.3**2 + 0.1**2)
    assert want - 2 * np.pi * (0.45 + 0.3 + 0.1) * 1e-4 <= mesh_area(res.mesh) <= want
    assert region_fraction(ts) == pytest.approx(want, rel=1e-2)
    # Two outer loops, one crossing the corner (0, 0): clipped to its quarter disc.
    corner = TrimLoop([nurbs_circle(0.2, (0.0, 0.0))])
    inner = TrimLoop([nurbs_circle(0.1, (0.6, 0.6))])
    ts = TrimmedSurface(SQUARE, (corner, inner))
    assert crosses_domain(ts)
    clipped = clip_to_domain(ts, 1e-4)
    assert len(clipped.loops) == 2 and all(lp.is_outer for lp in clipped.loops)
    got = mesh_area(tessellate_all([ts], 1e-4).mesh)
    want = np.pi * 0.04 / 4 + np.pi * 0.01
    assert want - 2 * np.pi * 0.3 * 1e-4 <= got <= want + 1e-12


def test_hostile_but_valid_loops_finish_within_tolerance() -> None:
    # A 400-vertex star with 2-degree spikes and a sliver 1e-4 wide: valid, so bounded.
    k = 200
    t = np.linspace(0, 2 * np.pi, 2 * k, endpoint=False)
    r = np.where(np.arange(2 * k) % 2 == 0, 0.45, 0.4)
    star = np.stack([0.5 + r * np.cos(t), 0.5 + r * np.sin(t)], -1)
    sliver = np.array([[0.05, 0.02], [0.95, 0.02], [0.95, 0.0201], [0.05, 0.0201], [0.05, 0.02]])
    ts = TrimmedSurface(SQUARE, (TrimLoop([np.vstack([star, star[:1]])]), TrimLoop([sliver])))
    res = tessellate_all([ts], 1e-3)
    x, y = star[:, 0], star[:, 1]
    want = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) + 0.9 * 1e-4
    assert mesh_area(res.mesh) == pytest.approx(want, rel=1e-9)
    assert res.chordal_error <= 1e-3
