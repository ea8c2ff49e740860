"""Simple analytic meshes for tests and scenes."""

from __future__ import annotations

import numpy as np

from .mesh import Mesh

__all__ = ["uv_sphere"]


def uv_sphere(radius: float = 1.0, n_lat: int = 64, n_lon: int = 128) -> Mesh:
    """A sphere centred at the origin with exact unit normals; poles on +Y and -Y.

    Returns a triangle Mesh with (n_lat - 1) n_lon + 2 vertices; uvs follow the lat-long
    convention (u around from +Z, v from +Y down).
    """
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
