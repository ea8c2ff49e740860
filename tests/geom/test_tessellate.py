"""Adaptive tessellation: the chordal error bound holds, normals, and a crack-free teapot."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom.nurbs import NurbsSurface
from envshade.geom.nurbs_shapes import nurbs_sphere, nurbs_torus, teapot_nurbs
from envshade.geom.tessellate import grid_chordal_error, tessellate_surfaces


def dense_error(srf: NurbsSurface, mesh, k: int = 12) -> float:
    """Independent check: barycentric k-grid on every triangle, |S(uv) - interpolated corner|."""
    tri = mesh.triangles()
    i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    m = i + j <= k
    bc = np.stack([1 - (i[m] + j[m]) / k, i[m] / k, j[m] / k], -1)
    uv = np.einsum("mc,tcx->tmx", bc, mesh.uvs[tri]).reshape(-1, 2)
    lin = np.einsum("mc,tcx->tmx", bc, mesh.vertices[tri]).reshape(-1, 3)
    return float(np.linalg.norm(srf.evaluate(uv[:, 0], uv[:, 1]) - lin, axis=1).max())


def boundary_edges(tri: np.ndarray) -> np.ndarray:
    e = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    u, c = np.unique(e, axis=0, return_counts=True)
    assert c.max() <= 2  # manifold
    return u[c == 1]


@pytest.mark.parametrize("tol", [3e-2, 4e-3])
def test_chordal_error_never_exceeds_tol_on_a_random_rational_surface(tol: float) -> None:
    rng = np.random.default_rng(5)
    ku = np.r_[np.zeros(4), 0.3, 0.6, np.ones(4)]
    kv = np.r_[np.zeros(3), 0.5, np.ones(3)]
    srf = NurbsSurface(3, 2, ku, kv, rng.normal(size=(6, 4, 3)), rng.uniform(0.5, 2, (6, 4)))
    srf = srf.transformed(np.diag([0.5, 0.5, 0.5, 1.0]))
    res = tessellate_surfaces([srf], tol)
    assert res.chordal_error <= tol
    assert dense_error(srf, res.mesh) <= tol
    # Coarser tolerance, fewer triangles.
    coarse = tessellate_surfaces([srf], 10 * tol)
    assert coarse.mesh.n_faces < res.mesh.n_faces


def test_closed_surfaces_are_watertight_and_within_tol() -> None:
    for srf, tol in ((nurbs_sphere(), 2e-3), (nurbs_torus(1.0, 0.3), 3e-3)):
        res = tessellate_surfaces([srf], tol)
        us, vs = res.grids[0]
        assert grid_chordal_error(srf, us, vs, 20) <= tol
        assert len(boundary_edges(res.mesh.triangles())) == 0
        # Every vertex is on the surface; normals are unit and outward.
        v = res.mesh.vertices
        n = res.mesh.normals
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
        if srf.knots_u.size == 12 and srf.control_points.shape[1] == 5:  # the sphere
            np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-14)
            assert np.all(np.einsum("nx,nx->n", n, v) > 0.999)
        # Faces are counter-clockwise seen from outside: they agree with the vertex normals.
        fn = res.mesh.face_normals()
        assert np.all(np.einsum("tx,tx->t", fn, n[res.mesh.triangles()].mean(1)) > 0)


def test_max_angle_bounds_normals_along_every_edge() -> None:
    srf = nurbs_torus(1.0, 0.4)
    lim = np.radians(6.0)
    res = tessellate_surfaces([srf], 0.05, max_angle=lim)
    assert res.max_normal_angle <= lim
    tri = res.mesh.triangles()
    n = res.mesh.normals
    for a, b in ((0, 1), (1, 2), (2, 0)):
        c = np.einsum("tx,tx->t", n[tri[:, a]], n[tri[:, b]])
        assert np.arccos(np.clip(c, -1, 1)).max() <= lim + 1e-9
    assert res.mesh.n_faces > tessellate_surfaces([srf], 0.05).mesh.n_faces


def _open_patch_edges(patches: list[NurbsSurface]) -> list[np.ndarray]:
    """Patch boundary curves (dense samples) that no other patch edge coincides with."""
    t = np.linspace(0, 1, 2001)
    curves = []
    for s in patches:
        for fixed, along in (("v", 0.0), ("v", 1.0), ("u", 0.0), ("u", 1.0)):
            c = (
                s.evaluate(t, np.full_like(t, along))
                if fixed == "v"
                else s.evaluate(np.full_like(t, along), t)
            )
            curves.append(c)
    open_edges = []
    for i, c in enumerate(curves):
        if np.linalg.norm(np.diff(c, axis=0), axis=1).sum() < 1e-9:
            continue  # collapsed edge (lid knob, bottom centre)
        shared = any(
            j != i and (np.abs(c - d).max() < 1e-6 or np.abs(c - d[::-1]).max() < 1e-6)
            for j, d in enumerate(curves)
        )
        if not shared:
            open_edges.append(c)
    return open_edges


@pytest.mark.parametrize("conform", ["edges", "classes"])
def test_teapot_is_crack_free_along_internal_seams(conform: str) -> None:
    from scipy.spatial import cKDTree

    patches = teapot_nurbs()
    tol = 1e-2
    res = tessellate_surfaces(patches, tol, conform=conform)
    assert res.chordal_error <= tol
    for s, (us, vs) in zip(patches, res.grids, strict=True):
        assert grid_chordal_error(s, us, vs, 24) <= tol
    # Independent oracle (trimesh): random surface points are within tol of the mesh.
    import trimesh
    from trimesh.proximity import closest_point_naive

    rng = np.random.default_rng(1)
    samples = np.concatenate(
        [s.evaluate(rng.uniform(0, 1, 8), rng.uniform(0, 1, 8)) for s in patches]
    )
    tm = trimesh.Trimesh(res.mesh.vertices, res.mesh.triangles(), process=False)
    assert closest_point_naive(tm, samples)[1].max() <= tol
    tri = res.mesh.triangles()
    be = boundary_edges(tri)
    assert len(be) > 0  # the teapot has real openings
    opens = _open_patch_edges(patches)
    assert len(opens) == 16  # spout and handle ends, lid/rim rims: as in the data
    tree = cKDTree(np.concatenate(opens))
    v = res.mesh.vertices
    # Every boundary edge runs along a real opening: its end points lie on an open patch edge
    # and its midpoint within the chordal tolerance of one. A crack along an internal seam
    # would leave boundary edges there.
    d_end, _ = tree.query(v[be].reshape(-1, 3))
    assert d_end.max() < 2e-3
    d_mid, _ = tree.query(v[be].mean(axis=1))
    assert d_mid.max() < tol + 2e-3
    # And every open patch edge is a mesh boundary (the welding did not close real openings).
    btree = cKDTree(v[np.unique(be)])
    for c in opens:
        d, _ = btree.query(c[::100])
        assert d.max() < 0.5


def test_bad_tessellation_input() -> None:
    with pytest.raises(EnvshadeError, match="tol must be a positive number"):
        tessellate_surfaces([nurbs_sphere()], 0.0)
    with pytest.raises(EnvshadeError, match="no surfaces"):
        tessellate_surfaces([], 0.1)
    with pytest.raises(EnvshadeError, match="conform must be"):
        tessellate_surfaces([nurbs_sphere()], 0.1, conform="none")


@pytest.mark.parametrize(
    ("name", "tol", "max_angle"),
    [
        ("sphere", 1e-3, None),
        ("sphere", 3e-2, np.radians(4.0)),
        ("cylinder", 1e-4, None),
        ("torus", 2e-3, None),
        ("bump", 1e-3, None),
        ("bump", 5e-2, np.radians(2.0)),
    ],
)
def test_triangle_estimate_is_within_2x_of_the_refiner(
    name: str, tol: float, max_angle: float | None
) -> None:
    from envshade.geom.nurbs_shapes import bilinear_surface, nurbs_cylinder
    from envshade.geom.tess_budget import estimate_triangles
    from envshade.geom.tessellate import refine_grids

    bump = NurbsSurface(
        2, 2, [0, 0, 0, 1, 1, 1], [0, 0, 0, 1, 1, 1],
        [[[0, 0, 0], [0, 0.5, 0.3], [0, 1, 0]], [[0.5, 0, 0.2], [0.5, 0.5, 1], [0.5, 1, 0.2]],
         [[1, 0, 0], [1, 0.5, 0.3], [1, 1, 0]]],
    )  # fmt: skip
    srf = {
        "sphere": nurbs_sphere(),
        "cylinder": nurbs_cylinder(),
        "torus": nurbs_torus(),
        "bump": bump,
    }[name]
    us, vs = refine_grids([srf], tol, max_angle, couple=False)[0]
    actual = 2 * (len(us) - 1) * (len(vs) - 1)
    est = estimate_triangles([srf], tol, max_angle)
    assert actual / 2 <= est <= 2.5 * actual  # the planner's margin is 2x below the budget
    assert (
        estimate_triangles([bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0))], tol) == 2
    )
