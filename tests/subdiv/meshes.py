"""Small test meshes for the subdivision tests (exact, deterministic)."""

from __future__ import annotations

import numpy as np

from envshade.geom import Mesh, shapes

CUBE_FACES = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]


def cube() -> Mesh:
    """The cube [-1, 1]^3, vertex index 4x + 2y + z, outward CCW quads."""
    v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    return Mesh(v, CUBE_FACES)


def grid(nx: int, ny: int, seed: int = 0, amplitude: float = 0.5) -> Mesh:
    """(nx x ny) quads; vertex (i, j) at (i, j, z_ij) with random heights, index i*(ny+1)+j."""
    rng = np.random.default_rng(seed)
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    z = rng.uniform(-amplitude, amplitude, size=i.shape)
    pts = np.stack([i, j, z], -1).reshape(-1, 3).astype(float)
    a = i[:-1, :-1] * (ny + 1) + j[:-1, :-1]
    quads = np.stack([a, a + ny + 1, a + ny + 2, a + 1], -1).reshape(-1, 4)
    return Mesh(pts, quads)


def torus(nu: int = 8, nv: int = 6, big: float = 1.0, small: float = 0.35) -> Mesh:
    """A quad torus around +Y, vertex index i*nv + j (i around the axis), no normals."""
    m = shapes.torus(big, small, nu, nv)
    return Mesh(m.vertices, m.faces)


def pentagon_pyramid() -> Mesh:
    """A pentagon with a triangle fan over it: mixed face sizes, closed."""
    t = 2 * np.pi * np.arange(5) / 5
    v = np.concatenate([np.stack([np.cos(t), np.zeros(5), -np.sin(t)], 1), [[0.0, 1.2, 0.0]]])
    faces = [[4, 3, 2, 1, 0]] + [[k, (k + 1) % 5, 5] for k in range(5)]
    return Mesh(v, faces)


def bspline_basis(t: np.ndarray) -> np.ndarray:
    """Uniform cubic B-spline basis B(t) centred at 0 (support [-2, 2])."""
    a = np.abs(t)
    return np.where(a < 1, (4 - 6 * a**2 + 3 * a**3) / 6, np.where(a < 2, (2 - a) ** 3 / 6, 0.0))
