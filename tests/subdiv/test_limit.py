import numpy as np
import pytest

from envshade.subdiv import build_stencils, limit, limit_stencils, subdivide

from .meshes import cube, grid, pentagon_pyramid, torus

CASES = [
    ("catmull-clark", torus, {}),
    ("catmull-clark", pentagon_pyramid, {}),
    ("catmull-clark", lambda: grid(3, 3, seed=1), {}),
    ("catmull-clark", lambda: grid(3, 3, seed=1), {"boundary": "edge-only"}),
    ("catmull-clark", cube, {"creases": {(0, 1): 10.0, (1, 3): 10.0}}),  # crease ends in darts
    ("catmull-clark", cube, {"creases": {(0, 1): 1.5, (1, 3): 2.0}, "corners": {7: 0.5}}),
    ("loop", lambda: torus().triangulate(), {}),
    ("loop", lambda: grid(3, 3, seed=2).triangulate(), {}),
    ("loop", lambda: grid(3, 3, seed=2).triangulate(), {"boundary": "edge-only"}),
    ("loop", lambda: cube().triangulate(), {"creases": {(0, 1): 10.0, (1, 3): 10.0}}),
]


@pytest.mark.parametrize(("scheme", "make", "kw"), CASES)
def test_limit_is_fixed_point_of_refinement(scheme, make, kw) -> None:
    m = make()
    p, n = limit(m, scheme, **kw)
    errs = []
    for levels in (3, 6):
        s = subdivide(m, scheme, levels=levels, **kw)
        errs.append(np.abs(s.vertices[: m.n_vertices] - p).max())
    assert errs[1] < 2e-3 and errs[1] < errs[0] / 4  # converging to the limit
    # Limit positions of a refined level agree with those of the control level.
    p6 = subdivide(m, scheme, levels=2, limit=True, **kw).vertices[: m.n_vertices]
    assert np.abs(p6 - p).max() < 1e-10
    assert np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-12


@pytest.mark.parametrize(("scheme", "make", "kw"), CASES)
def test_limit_normals_orthogonal_to_tangents_and_outward(scheme, make, kw) -> None:
    m = make()
    table = build_stencils(m, scheme, 1, **kw)
    pts = table.apply(m.vertices)
    pos, t1, t2 = limit_stencils(table).evaluate(pts)
    n = np.cross(t1, t2)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    assert np.abs(np.einsum("ij,ij->i", n, t1)).max() < 1e-12 * np.abs(t1).max()
    assert np.abs(np.einsum("ij,ij->i", n, t2)).max() < 1e-12 * np.abs(t2).max()
    # Same side as the faces of a finely refined mesh (creases: at least within 90 degrees).
    fine = subdivide(m, scheme, levels=6, **kw)
    vn = fine.vertex_normals()[: len(n)]
    dots = np.einsum("ij,ij->i", vn, n)
    # Creases: normals are discontinuous there (one side's). Edge-only corners of one face:
    # the cross tangent is OpenSubdiv's average of the two boundary edges, an approximation
    # (the local eigenvalues there are 1, 1/2, 1/4, 1/4: no first-order tangent plane).
    bound = 0.7 if kw.get("creases") else (0.98 if kw.get("boundary") == "edge-only" else 0.999)
    assert dots.min() > bound


def test_limit_tangents_match_refined_geometry_on_smooth_surface() -> None:
    m = torus(10, 8)
    for scheme, mm in (("catmull-clark", m), ("loop", m.triangulate())):
        _, n = limit(mm, scheme)
        fine = subdivide(mm, scheme, levels=6)
        vn = fine.vertex_normals()[: mm.n_vertices]
        assert np.einsum("ij,ij->i", vn, n).min() > 0.9999


def test_limit_on_teapot_with_nonmanifold_vertex_and_boundaries() -> None:
    from envshade.geom import teapot
    from envshade.subdiv import build_topology

    m = teapot(3)
    assert not build_topology(m).vertex_manifold.all()  # a pinched vertex on a handle end
    for scheme, mm in (("loop", m), ("catmull-clark", m)):
        p, n = limit(mm, scheme)
        assert np.isfinite(p).all() and np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-12
