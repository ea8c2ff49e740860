import numpy as np
from scipy.spatial import cKDTree

from envshade.subdiv import build_stencils, limit, subdivide

from .meshes import bspline_basis, cube, torus


def _ring(nu: int = 8, nv: int = 6, j: int = 0) -> list[int]:
    return [i * nv + j for i in range(nu)]


def test_sharp_chain_is_cubic_bspline_of_its_vertices() -> None:
    nu, nv = 8, 6
    m = torus(nu, nv)
    rng = np.random.default_rng(4)
    m = m.replace(vertices=m.vertices + rng.normal(scale=0.05, size=m.vertices.shape))
    chain = _ring(nu, nv)
    creases = {(chain[k], chain[(k + 1) % nu]): 10.0 for k in range(nu)}
    ctrl = m.vertices[chain]  # closed cubic B-spline control polygon
    for scheme, mm in (("catmull-clark", m), ("loop", m.triangulate())):
        p, _ = limit(mm, scheme, creases=creases)
        ref = (np.roll(ctrl, 1, 0) + 4 * ctrl + np.roll(ctrl, -1, 0)) / 6
        assert np.abs(p[chain] - ref).max() < 1e-12
        # After refinement the chain's limit points are the curve at t = k / 4.
        s = subdivide(mm, scheme, levels=2, creases=creases, limit=True)
        t = np.arange(4 * nu) / 4.0
        k = np.arange(nu)
        d = (t[:, None] - k[None, :] + nu / 2) % nu - nu / 2  # periodic parameter distance
        curve = bspline_basis(d) @ ctrl
        dist = np.linalg.norm(s.vertices[None, :, :] - curve[:, None, :], axis=2).min(axis=1)
        assert dist.max() < 1e-12


def test_semi_sharp_is_sharp_for_s_levels_then_smooth() -> None:
    m = torus()
    chain = _ring()
    for s in (1.0, 2.0, 3.0):
        semi = {(chain[k], chain[(k + 1) % 8]): s for k in range(8)}
        sharp = {e: 10.0 for e in semi}
        n = int(s)
        a = subdivide(m, levels=n, creases=semi)
        b = subdivide(m, levels=n, creases=sharp)
        assert np.abs(a.vertices - b.vertices).max() < 1e-13  # sharp for s levels
        c = subdivide(m, levels=n + 2, creases=semi)
        d = subdivide(b, levels=2)  # ... and smooth after (edges renumbered: match points)
        dist, idx = cKDTree(d.vertices).query(c.vertices)
        assert dist.max() < 1e-13 and len(np.unique(idx)) == d.n_vertices
    # fractional sharpness: the edge points blend sharp and smooth rules
    half = {(chain[0], chain[1]): 0.5}
    t_half = build_stencils(m, levels=1, creases=half).apply(m.vertices)
    t_0 = subdivide(m, levels=1).vertices
    t_1 = build_stencils(m, levels=1, creases={(chain[0], chain[1]): 1.0}).apply(m.vertices)
    assert np.abs(t_half - 0.5 * (t_0 + t_1)).max() < 1e-13


def test_corner_never_moves() -> None:
    m = cube()
    for scheme, mm in (("catmull-clark", m), ("loop", m.triangulate())):
        for levels in (1, 3):
            s = subdivide(mm, scheme, levels=levels, corners={5: 10.0})
            assert np.array_equal(s.vertices[5], mm.vertices[5])
        p, _ = limit(mm, scheme, corners={5: 10.0})
        assert np.array_equal(p[5], mm.vertices[5])


def test_boundary_corner_rules() -> None:
    from .meshes import grid

    g = grid(2, 2)
    s = subdivide(g, levels=2)  # edge-and-corner: the four corners stay
    corners = [0, 2, 6, 8]
    assert np.array_equal(s.vertices[corners], g.vertices[corners])
    e = subdivide(g, levels=1, boundary="edge-only")
    v0 = 0.75 * g.vertices[0] + 0.125 * (g.vertices[1] + g.vertices[3])
    assert np.allclose(e.vertices[0], v0, atol=1e-15)


def test_chaikin_differs_only_where_semisharp_edges_meet() -> None:
    m = torus()
    chain = _ring()
    uniform_s = {(chain[k], chain[(k + 1) % 8]): 2.0 for k in range(8)}
    # equal sharpness along a chain: Chaikin's average is the same, results agree
    a = subdivide(m, levels=3, creases=uniform_s)
    b = subdivide(m, levels=3, creases=uniform_s, crease_rule="chaikin")
    assert np.abs(a.vertices - b.vertices).max() < 1e-13
    varied = {e: 1.0 + (k % 2) * 2.0 for k, e in enumerate(uniform_s)}
    a = subdivide(m, levels=3, creases=varied)
    b = subdivide(m, levels=3, creases=varied, crease_rule="chaikin")
    assert np.abs(a.vertices - b.vertices).max() > 1e-4


def test_crease_angle_keeps_a_cube_a_cube() -> None:
    from envshade.subdiv import build_topology, crease_angle_sharpness

    m = cube()
    es = crease_angle_sharpness(build_topology(m), m.vertices, 30.0)
    assert np.all(es == 10.0)  # every cube edge is 90 degrees
    s = subdivide(m, levels=3, edge_sharpness=es)
    # corners stay, edges stay straight, faces stay flat: every point on the cube's surface
    assert np.allclose(np.abs(s.vertices).max(axis=1), 1.0, atol=1e-14)
    assert np.allclose(np.abs(s.vertices).min(), 0.0, atol=1e-14)
    flat = crease_angle_sharpness(build_topology(m), m.vertices, 120.0)
    assert not flat.any()
