from __future__ import annotations

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom import Mesh, bernstein_matrix, bezier_patch_grid

CUBE_V = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float
)
CUBE_F = np.array(
    [[0, 3, 2, 1], [4, 5, 6, 7], [0, 1, 5, 4], [2, 3, 7, 6], [1, 2, 6, 5], [0, 4, 7, 3]]
)


def test_quads_stay_quads_and_mixed_faces_are_compact() -> None:
    m = Mesh(CUBE_V, CUBE_F)
    assert m.is_uniform and m.faces.shape == (6, 4)  # type: ignore[union-attr]
    mixed = Mesh(CUBE_V, [[0, 1, 2], [0, 2, 3, 4], [4, 5, 6, 7, 1]])
    assert mixed.face_sizes.tolist() == [3, 4, 5]
    assert mixed.face_indices.size == 12
    assert [f.tolist() for f in mixed.faces] == [[0, 1, 2], [0, 2, 3, 4], [4, 5, 6, 7, 1]]
    assert mixed.triangles().shape == (1 + 2 + 3, 3)


def test_cube_normals_bounds_and_immutability() -> None:
    m = Mesh(CUBE_V, CUBE_F)
    fn = m.face_normals()
    centre = CUBE_V.mean(0)
    fc = CUBE_V[CUBE_F].mean(1)
    assert np.all(np.einsum("ij,ij->i", fn, fc - centre) > 0.49)  # outward, CCW
    vn = m.vertex_normals()
    assert np.allclose(vn, (CUBE_V - centre) / np.linalg.norm(CUBE_V - centre, axis=1)[:, None])
    assert np.allclose(m.bounds(), [[0, 0, 0], [1, 1, 1]])
    with pytest.raises(ValueError):
        m.vertices[0, 0] = 5.0
    t = m.triangulate()
    assert t.is_triangles and t.n_faces == 12
    assert np.allclose(t.vertex_normals(), vn)


def test_bad_faces_raise() -> None:
    with pytest.raises(EnvshadeError, match="outside"):
        Mesh(CUBE_V, [[0, 1, 99]])
    with pytest.raises(EnvshadeError, match="needs >= 3"):
        Mesh(CUBE_V, [[0, 1]])


def test_bernstein_partition_of_unity_and_derivative() -> None:
    t = np.linspace(0, 1, 11)
    for p in range(1, 7):
        assert np.allclose(bernstein_matrix(p, t).sum(1), 1.0)
        h = 1e-6
        fd = (bernstein_matrix(p, t[1:-1] + h) - bernstein_matrix(p, t[1:-1] - h)) / (2 * h)
        assert np.allclose(bernstein_matrix(p, t[1:-1], 1), fd, atol=1e-6)


def test_bezier_patch_reproduces_bilinear_and_de_casteljau() -> None:
    # A bicubic patch whose control net lies on a bilinear map reproduces it exactly.
    g = np.linspace(0, 1, 4)
    uu, vv = np.meshgrid(g, g, indexing="ij")
    net = np.stack([uu, vv, uu * vv], -1)
    t = np.linspace(0, 1, 7)
    s = bezier_patch_grid(net, t, t)
    tu, tv = np.meshgrid(t, t, indexing="ij")
    assert np.allclose(s, np.stack([tu, tv, tu * tv], -1), atol=1e-14)

    # Random net: compare with repeated linear interpolation (de Casteljau) at one point.
    rng = np.random.default_rng(0)
    net = rng.normal(size=(4, 3, 3))

    def casteljau(pts: np.ndarray, x: float) -> np.ndarray:
        while len(pts) > 1:
            pts = (1 - x) * pts[:-1] + x * pts[1:]
        return pts[0]

    u, v = 0.3, 0.8
    ref = casteljau(np.array([casteljau(row, v) for row in net]), u)
    assert np.allclose(bezier_patch_grid(net, [u], [v])[0, 0], ref)
