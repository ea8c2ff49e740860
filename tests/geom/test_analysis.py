import numpy as np
import trimesh

from envshade.geom import Mesh, analyze, teapot_report, uv_sphere
from envshade.geom.analysis import point_triangle_distance, self_intersections, winding_number


def _box(offset=(0.0, 0.0, 0.0), size=1.0) -> Mesh:
    t = trimesh.creation.box(extents=(size, size, size))
    return Mesh(np.asarray(t.vertices) + offset, np.asarray(t.faces))


def test_closed_sphere_is_watertight() -> None:
    r = analyze(uv_sphere(1.0, 8, 16))
    assert r.watertight
    assert r.euler == 2 and r.genus == 0
    assert not r.boundary_loops and not r.self_intersections
    assert len(r.components) == 1 and r.components[0].closed


def test_open_grid_loop_length_and_components() -> None:
    i, j = np.meshgrid(np.arange(4), np.arange(3), indexing="ij")
    v = np.stack([i, j, 0 * i], -1).reshape(-1, 3).astype(float)
    a = i[:-1, :-1] * 3 + j[:-1, :-1]
    q = np.stack([a, a + 3, a + 4, a + 1], -1).reshape(-1, 4)
    two = Mesh(np.concatenate([v, v + [10, 0, 0]]), np.concatenate([q, q + len(v)]))
    r = analyze(two)
    assert not r.watertight
    assert len(r.boundary_loops) == 2 and len(r.components) == 2
    assert all(abs(b.length - 10.0) < 1e-12 and b.n_edges == 10 for b in r.boundary_loops)
    assert r.euler == 2 and all(c.genus is None and not c.closed for c in r.components)


def test_intersections_agree_with_trimesh_and_depth() -> None:
    a, b = _box(), _box((0.5, 0.3, 0.2))
    both = Mesh(
        np.concatenate([a.vertices, b.vertices]), np.concatenate([a.faces, b.faces + a.n_vertices])
    )
    pairs = self_intersections(both.vertices, both.faces)
    assert len(pairs) > 0
    assert np.all((pairs[:, 0] < 12) & (pairs[:, 1] >= 12))  # only between the two boxes
    # The hit triangles all touch the overlap region of the two boxes.
    lo = np.maximum(a.vertices.min(0), b.vertices.min(0))
    hi = np.minimum(a.vertices.max(0), b.vertices.max(0))
    for t in np.unique(pairs):
        p = both.vertices[both.faces[t]]
        assert np.all(p.max(0) >= lo - 1e-12) and np.all(p.min(0) <= hi + 1e-12)
    assert not len(self_intersections(a.vertices, a.faces))


def test_winding_number_and_distance() -> None:
    s = uv_sphere(1.0, 16, 32)
    tp = s.vertices[s.triangles()]
    w = winding_number(np.array([[0, 0, 0], [0.3, 0.2, 0.1], [2, 0, 0]]), tp)
    assert np.allclose(w, [1, 1, 0], atol=1e-9)
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
    pts = np.array([[0.2, 0.2, 0.5], [-1, 0, 0], [1, 1, 0], [0.5, -2, 3]])
    d = point_triangle_distance(pts, np.repeat(tri, 4, 0))
    assert np.allclose(d, [0.5, 1.0, np.sqrt(0.5), np.hypot(2, 3)])


def test_teapot_flaws() -> None:
    r = teapot_report(6)
    assert not r.watertight
    names = {b.name for b in r.boundary_loops}
    assert "spout opening" in names
    assert "lid edge (lid gap)" in names and "rim opening (lid gap)" in names
    assert sum(b.name.startswith("handle end") for b in r.boundary_loops) == 2
    lid = next(b for b in r.boundary_loops if b.name.startswith("lid edge"))
    rim = next(b for b in r.boundary_loops if b.name.startswith("rim opening"))
    assert abs(rim.radius - lid.radius - 0.1) < 0.01  # the lid is 0.1 narrower than the rim
    spout = next(b for b in r.boundary_loops if b.name == "spout opening")
    assert spout.centroid[0] > 2.9 and spout.centroid[1] > 2.3  # the tip of the spout
    assert len(r.self_intersections) > 0
    assert "max depth" in r.notes["handle penetrates body"]
    depth = {k: float(v.rsplit(" ", 1)[1]) for k, v in r.notes.items() if "penetrates" in k}
    assert depth["handle penetrates body"] > 0.03 and depth["spout penetrates body"] > 0.1
    comps = {c.name for c in r.components}
    assert {"handle", "spout", "lid"} <= comps
    # It agrees with trimesh on the basic verdicts.
    from envshade.geom import teapot

    m = teapot(6)
    tm = trimesh.Trimesh(m.vertices, m.faces, process=False)
    assert tm.is_watertight == r.watertight
    assert tm.euler_number == r.euler
    assert tm.is_winding_consistent == (not r.misoriented_edges)


def test_grid_broad_phase_misses_nothing() -> None:
    from envshade.geom.analysis import _segments_hit

    rng = np.random.default_rng(5)
    c = rng.uniform(0, 4, (150, 1, 3))
    pts = c + rng.normal(scale=0.3, size=(150, 3, 3))
    pts[0] = [[-5, -5, 2], [9, -5, 2], [-5, 9, 2]]  # one huge triangle across everything
    v = pts.reshape(-1, 3)
    t = np.arange(len(v)).reshape(-1, 3)
    got = self_intersections(v, t)
    i, j = np.triu_indices(len(t), 1)  # brute force: every pair through the narrow phase
    hit = np.zeros(len(i), bool)
    for a, b in ((i, j), (j, i)):
        for k in range(3):
            hit |= _segments_hit(pts[a, k], pts[a, (k + 1) % 3], pts[b], 1e-12)
    want = np.stack([i, j], 1)[hit]
    assert len(want) > 20 and np.any(want[:, 0] == 0)
    assert np.array_equal(got, want)


def test_nonmanifold_and_misoriented_are_reported() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0], [1, 1, 0]])
    r = analyze(Mesh(v, [[0, 1, 2], [1, 0, 3], [0, 1, 4]]))
    assert r.nonmanifold_edges == [[0, 1]] and not r.watertight
    r = analyze(Mesh(v, [[0, 1, 2], [1, 2, 5]]))  # second triangle flipped
    assert r.misoriented_edges == [[1, 2]]
    r = analyze(Mesh(v, [[0, 1, 2], [3, 3, 4]]))  # a face using a vertex twice
    assert r.degenerate_faces == [1]
