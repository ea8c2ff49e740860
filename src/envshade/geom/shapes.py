"""Simple analytic meshes for tests and scenes."""

from __future__ import annotations

import numpy as np

from ..checks import as_float, as_int
from ..limits import check_memory
from .mesh import Mesh

__all__ = ["uv_sphere", "torus"]

#: Peak bytes per triangle of a built mesh (vertices, normals, uvs, faces, temporaries).
_BYTES_PER_TRIANGLE = 200


def _check(triangles: float, what: str) -> None:
    check_memory(triangles * _BYTES_PER_TRIANGLE, f"{what} of {triangles:.0f} triangles")


def uv_sphere(radius: float = 1.0, n_lat: int = 64, n_lon: int = 128) -> Mesh:
    """A sphere centred at the origin with exact unit normals; poles on +Y and -Y.

    Returns a triangle Mesh with (n_lat - 1) n_lon + 2 vertices; uvs follow the lat-long
    convention (u around from +Z, v from +Y down).
    """
    radius = as_float("radius", radius, lo=0.0, lo_open=True)
    n_lat = as_int("n_lat", n_lat, lo=2)
    n_lon = as_int("n_lon", n_lon, lo=3)
    _check(2.0 * n_lat * n_lon, "a UV sphere")
    v = np.arange(1, n_lat) / n_lat
    u = np.arange(n_lon) / n_lon
    from ..conventions import latlong_uv_to_dir

    ring = latlong_uv_to_dir(u[None, :], v[:, None]).reshape(-1, 3)
    dirs = np.concatenate([[[0.0, 1.0, 0.0]], ring, [[0.0, -1.0, 0.0]]])
    uvs = np.concatenate(
        [[[0.5, 0.0]], np.stack(np.meshgrid(u, v), -1).reshape(-1, 2), [[0.5, 1.0]]]
    )
    rows = n_lat - 1
    idx = 1 + np.arange(rows * n_lon).reshape(rows, n_lon)
    nxt = np.roll(idx, -1, axis=1)
    top = np.stack([np.zeros(n_lon, np.int64), nxt[0], idx[0]], 1)
    bot_pole = len(dirs) - 1
    bottom = np.stack([np.full(n_lon, bot_pole), idx[-1], nxt[-1]], 1)
    a, b, c, d = idx[:-1], idx[1:], nxt[1:], nxt[:-1]
    quads = np.concatenate(
        [np.stack([a, c, b], -1).reshape(-1, 3), np.stack([a, d, c], -1).reshape(-1, 3)]
    )
    tris = np.concatenate([top, quads, bottom])
    return Mesh(radius * dirs, tris, normals=dirs, uvs=uvs)


def torus(major: float = 1.0, minor: float = 0.35, n_major: int = 96, n_minor: int = 48) -> Mesh:
    """Quad torus around the Y axis with radii ``major`` and ``minor``; exact unit normals.

    Returns a Mesh of n_major x n_minor vertices (vertex i * n_minor + j: i around the Y axis
    from +Z toward +X, j around the tube) and as many CCW quads, normals pointing outward.
    """
    major = as_float("major", major, lo=0.0, lo_open=True)
    minor = as_float("minor", minor, lo=0.0, lo_open=True)
    n_major = as_int("n_major", n_major, lo=3)
    n_minor = as_int("n_minor", n_minor, lo=3)
    _check(2.0 * n_major * n_minor, "a torus")
    u = 2.0 * np.pi * np.arange(n_major) / n_major
    v = 2.0 * np.pi * np.arange(n_minor) / n_minor
    uu, vv = np.meshgrid(u, v, indexing="ij")
    nrm = np.stack([np.cos(vv) * np.sin(uu), np.sin(vv), np.cos(vv) * np.cos(uu)], -1)
    ring = np.stack([np.sin(uu), np.zeros_like(uu), np.cos(uu)], -1)
    pos = major * ring + minor * nrm
    idx = np.arange(n_major * n_minor).reshape(n_major, n_minor)
    a = idx
    b = np.roll(idx, -1, axis=0)
    c = np.roll(np.roll(idx, -1, axis=0), -1, axis=1)
    d = np.roll(idx, -1, axis=1)
    quads = np.stack([a, b, c, d], -1).reshape(-1, 4)
    return Mesh(pos.reshape(-1, 3), quads, normals=nrm.reshape(-1, 3))
