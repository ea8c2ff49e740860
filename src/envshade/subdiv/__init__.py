"""Subdivision surfaces: topology, Catmull-Clark, Loop, creases, limit evaluation.

All topology work is done once and turned into sparse stencil matrices
(:class:`~envshade.subdiv.stencils.StencilTable`), following OpenSubdiv's rules and semantics
(``Sdc``: boundary interpolation, edge/vertex sharpness, uniform/Chaikin decay, smooth / dart /
crease / corner rules with fractional blends).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..geom.mesh import Mesh
from .creases import INFINITE, crease_angle_sharpness
from .limit import LimitStencils, limit_masks, limit_normals, limit_stencils
from .stencils import SCHEMES, StencilTable, build_stencils, check_subdivision
from .topology import Topology, build_topology

__all__ = [
    "INFINITE",
    "SCHEMES",
    "LimitStencils",
    "StencilTable",
    "Topology",
    "build_stencils",
    "build_topology",
    "check_subdivision",
    "crease_angle_sharpness",
    "limit",
    "limit_masks",
    "limit_normals",
    "limit_stencils",
    "subdivide",
]


def subdivide(
    mesh: Mesh,
    scheme: str = "catmull-clark",
    levels: int = 1,
    creases: Mapping[tuple[int, int], float] | None = None,
    corners: Mapping[int, float] | None = None,
    boundary: str = "edge-and-corner",
    crease_rule: str = "uniform",
    *,
    limit: bool = False,
    edge_sharpness: ArrayLike | None = None,
) -> Mesh:
    """Uniformly refine ``mesh`` ``levels`` times with ``scheme`` ("catmull-clark" | "loop").

    creases : {(v0, v1): sharpness} for edges (0 smooth, >= 10 infinitely sharp)
    corners : {v: sharpness} for vertices
    boundary : "edge-and-corner" (boundary vertices of one face stay put) or "edge-only"
    crease_rule : "uniform" or "chaikin" decay of semi-sharp creases
    limit : push the refined vertices to the limit surface and attach limit normals
    edge_sharpness : optional (E,) sharpness in :func:`build_topology` edge order (e.g. from
        :func:`crease_angle_sharpness`), combined with ``creases`` by maximum.

    Per-vertex uvs of ``mesh`` are refined with the same stencils. Returns a new Mesh
    (Catmull-Clark: quads; Loop: triangles).
    """
    check_subdivision(mesh, scheme, levels, limit)
    table = build_stencils(
        mesh, scheme, levels, creases, corners, boundary, crease_rule, edge_sharpness
    )
    out = table.mesh(mesh.vertices, uvs=mesh.uvs)
    if not limit:
        return out
    ls = limit_stencils(table)
    p, t1, t2 = ls.evaluate(out.vertices)
    n = limit_normals(t1, t2, fallback=out.vertex_normals())
    return out.replace(vertices=p, normals=n)


def limit(
    mesh: Mesh,
    scheme: str = "catmull-clark",
    creases: Mapping[tuple[int, int], float] | None = None,
    corners: Mapping[int, float] | None = None,
    boundary: str = "edge-and-corner",
    crease_rule: str = "uniform",
    *,
    edge_sharpness: ArrayLike | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Limit-surface positions and unit normals at the control vertices: ((n, 3), (n, 3))."""
    table = build_stencils(mesh, scheme, 0, creases, corners, boundary, crease_rule, edge_sharpness)
    ls = limit_stencils(table)
    p, t1, t2 = ls.evaluate(mesh.vertices)
    return p, limit_normals(t1, t2, fallback=mesh.vertex_normals())
