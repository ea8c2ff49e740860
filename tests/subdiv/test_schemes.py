import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from envshade.errors import EnvshadeError
from envshade.geom import uv_sphere
from envshade.subdiv import build_stencils, limit, subdivide

from .meshes import bspline_basis, cube, grid, pentagon_pyramid, torus


def _bspline_z(pts: np.ndarray, spacing: float, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Height of the uniform bicubic B-spline with control heights at (x, y) = pts[:, :2]."""
    bu = bspline_basis((u[:, None] - pts[None, :, 0]) / spacing)
    bv = bspline_basis((v[:, None] - pts[None, :, 1]) / spacing)
    return (bu * bv) @ pts[:, 2]


def test_catmull_clark_reproduces_bicubic_bspline() -> None:
    m = grid(8, 8, seed=3)
    rng = np.random.default_rng(0)
    u, v = rng.uniform(3.0, 5.0, 50), rng.uniform(3.0, 5.0, 50)  # well inside the interior
    ref = _bspline_z(m.vertices, 1.0, u, v)
    for levels in (1, 2):
        s = subdivide(m, levels=levels)
        # Linear precision: refined x, y are the refined knots; z the refined control heights.
        xy = s.vertices[:, :2] * 2**levels
        assert np.allclose(xy, np.round(xy), atol=1e-12)
        got = _bspline_z(s.vertices, 0.5**levels, u, v)
        assert np.abs(got - ref).max() < 1e-12
    # Limit positions at the control vertices are the B-spline at the knots.
    p, _ = limit(m)
    inner = (
        (m.vertices[:, 0] > 1.5)
        & (m.vertices[:, 0] < 6.5)
        & (m.vertices[:, 1] > 1.5)
        & (m.vertices[:, 1] < 6.5)
    )
    z = _bspline_z(m.vertices, 1.0, m.vertices[inner, 0], m.vertices[inner, 1])
    assert np.abs(p[inner, 2] - z).max() < 1e-12


def _lattice(n: int = 8) -> tuple[np.ndarray, np.ndarray]:
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    a = i[:-1, :-1] * (n + 1) + j[:-1, :-1]
    b, c, d = a + n + 1, a + n + 2, a + 1
    tris = np.concatenate(
        [np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)]
    )
    xy = np.stack([i - 0.5 * j, np.sqrt(3) / 2 * j], -1).reshape(-1, 2)  # regular lattice
    return xy, tris


def test_loop_regular_limit_mask_is_box_spline() -> None:
    from envshade.geom import Mesh

    xy, tris = _lattice()
    centre = 4 * 9 + 4
    z = np.zeros(len(xy))
    z[centre] = 1.0
    m = Mesh(np.column_stack([xy, z]), tris)
    p, _ = limit(m, "loop")
    # Quartic box spline M222 at the lattice: 1/2 at the centre, 1/12 at the six neighbours.
    nb = np.flatnonzero(np.abs(np.linalg.norm(xy - xy[centre], axis=1) - 1) < 1e-9)
    assert len(nb) == 6
    assert abs(p[centre, 2] - 0.5) < 1e-12
    assert np.abs(p[nb, 2] - 1 / 12).max() < 1e-12
    far = np.linalg.norm(xy - xy[centre], axis=1) > 1.5
    assert np.abs(p[far, 2]).max() < 1e-12
    # ... and many levels of refinement converge to it.
    s = subdivide(m, "loop", levels=7)
    assert abs(s.vertices[centre, 2] - 0.5) < 1e-4


def _osd(m, levels):
    from pyOpenSubdiv.pysubdivision import pysubdivide

    faces = [f.tolist() for f in np.split(m.face_indices, m.face_offsets[1:-1])]
    r = pysubdivide(
        levels, m.vertices.tolist(), faces, m.face_indices.tolist(), m.face_sizes.tolist()
    )
    return np.asarray(r["vertices"], float), np.asarray(r["faces"])


@pytest.mark.parametrize("make", [torus, cube, pentagon_pyramid, lambda: grid(3, 2)])
def test_catmull_clark_matches_pyopensubdiv(make) -> None:
    m = make()
    for levels in (1, 2, 3):
        ov, of = _osd(m, levels)
        # pyopensubdiv's refiner interpolates boundaries edge-only. Vertices and faces come out
        # in OpenSubdiv's order (vertex, face, edge points; Vtr's edge numbering), index by index.
        s = subdivide(m, levels=levels, boundary="edge-only")
        assert s.vertices.shape == ov.shape
        assert np.abs(s.vertices - ov).max() < 1e-6  # pyopensubdiv returns float32
        assert np.array_equal(s.faces, of)


@pytest.mark.parametrize("make", [lambda: torus().triangulate(), lambda: uv_sphere(1, 6, 8)])
def test_loop_matches_trimesh(make) -> None:
    m = make()
    for levels in (1, 2):
        tv, tf = trimesh.remesh.subdivide_loop(m.vertices, m.faces, iterations=levels)
        s = subdivide(m, "loop", levels=levels)
        d, idx = cKDTree(tv).query(s.vertices)
        assert len(np.unique(idx)) == len(tv)
        assert d.max() < 1e-12
        assert {tuple(sorted(f)) for f in idx[s.faces]} == {tuple(sorted(f)) for f in tf}


def test_stencils_reapply_and_carry_uvs() -> None:
    m = torus()
    t = build_stencils(m, levels=2)
    moved = m.vertices * 1.5 + 0.25
    assert np.allclose(
        t.apply(moved), subdivide(m.replace(vertices=moved), levels=2).vertices, atol=1e-13
    )
    assert np.allclose(t.composed() @ moved, t.apply(moved), atol=1e-13)
    colours = np.random.default_rng(0).uniform(size=(m.n_vertices, 3))
    assert t.apply(colours).shape == (t.n_refined, 3)
    uvm = m.replace(uvs=m.vertices[:, :2])
    s = subdivide(uvm, levels=1)
    assert s.uvs is not None and np.allclose(s.uvs, s.vertices[:, :2])


def test_loop_rejects_quads() -> None:
    with pytest.raises(EnvshadeError, match="Loop subdivision needs triangles, but face 0"):
        subdivide(cube(), "loop")


def test_bad_options() -> None:
    with pytest.raises(EnvshadeError, match="scheme"):
        subdivide(cube(), "butterfly")
    with pytest.raises(EnvshadeError, match="boundary"):
        subdivide(cube(), boundary="none")
    with pytest.raises(EnvshadeError, match="not an edge"):
        subdivide(cube(), creases={(0, 7): 2.0})
