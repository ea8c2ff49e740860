import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom import Mesh
from envshade.subdiv import build_topology

from .meshes import cube, grid


def test_cube_edges_and_rings() -> None:
    t = build_topology(cube())
    assert t.n_edges == 12
    assert np.all(t.edge_nfaces == 2)
    assert not t.vertex_boundary.any()
    order, off = t.rings
    assert np.all(np.diff(off) == 3)
    # consecutive ring corners are twin(prev(h)): rotation around the vertex
    for v in range(8):
        hs = order[off[v] : off[v + 1]]
        assert np.all(t.he_src[hs] == v)
        for a, b in zip(hs, np.roll(hs, -1), strict=True):
            assert t.he_twin[t.he_prev[a]] == b


def test_grid_boundary_rings_start_at_boundary() -> None:
    m = grid(3, 2)
    t = build_topology(m)
    assert t.boundary_edges.sum() == 2 * (3 + 2)
    order, off = t.rings
    for v in np.flatnonzero(t.vertex_boundary):
        h0 = order[off[v]]
        assert t.edge_nfaces[t.he_edge[h0]] == 1  # leading edge is a boundary edge
        hl = order[off[v + 1] - 1]
        assert t.edge_nfaces[t.he_edge[t.he_prev[hl]]] == 1  # and so is the trailing one


def test_nonmanifold_edge_is_named() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1.0]])
    m = Mesh(v, [[0, 1, 2], [1, 0, 3], [0, 1, 4]])
    with pytest.raises(EnvshadeError, match=r"non-manifold edge \(0, 1\).*3 faces"):
        build_topology(m, name="x.obj")


def test_orientation_is_checked() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]])
    m = Mesh(v, [[0, 1, 2], [1, 2, 3]])  # second face flipped: both run 1 -> 2
    with pytest.raises(EnvshadeError, match=r"x.obj: inconsistent orientation at edge \(1, 2\)"):
        build_topology(m, name="x.obj")


def test_bowtie_vertex_is_nonmanifold() -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0.0]])
    t = build_topology(Mesh(v, [[0, 1, 2], [0, 3, 4]]))
    assert t.vertex_fans.tolist() == [2, 1, 1, 1, 1]
    assert not t.vertex_manifold[0]


def test_rings_of_two_cones_sharing_an_apex() -> None:
    # two closed fans (double cone pinched at vertex 0): rings must terminate and cover all
    ring = np.array([[np.cos(t), np.sin(t), 0.0] for t in np.linspace(0, 2 * np.pi, 5)[:-1]])
    v = np.concatenate([[[0, 0, 0]], ring + [0, 0, 1], ring - [0, 0, 1]])
    top = [[0, 1 + k, 1 + (k + 1) % 4] for k in range(4)]
    bot = [[0, 5 + (k + 1) % 4, 5 + k] for k in range(4)]
    t = build_topology(Mesh(v, top + bot))
    order, off = t.rings
    assert sorted(order[off[0] : off[1]].tolist()) == sorted(np.flatnonzero(t.he_src == 0))
    assert t.vertex_fans[0] == 2
