"""One Loop refinement step as a sparse stencil matrix (Loop 1987, triangles only).

Masks are OpenSubdiv's ``Sdc::Scheme<SCHEME_LOOP>`` (Loop's original weights, not Warren's):

* edge point: smooth ``3/8 (a + b) + 1/8 (c + d)`` (c, d opposite corners), sharp
  ``(a + b)/2``, semi-sharp ``s < 1`` the blend;
* vertex point of valence n: smooth ``(1 - n beta) V + beta sum(e_i)`` with
  ``beta = (5/8 - (3/8 + cos(2 pi / n)/4)^2) / n``; crease ``3/4 V + 1/8 (e_a + e_b)``;
  corner ``V``; fractional blends as in :mod:`envshade.subdiv.creases`.

Child vertex order: the V vertex points then the E edge points. Each triangle (a, b, c) with
edge points ab, bc, ca becomes (a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..errors import EnvshadeError
from .catmull_clark import Refinement, child_sharpness, scale_rows, vertex_blend
from .creases import Sharpness
from .topology import Topology

__all__ = ["refine_loop", "loop_beta", "require_triangles"]

FloatArray = NDArray[np.float64]


def loop_beta(n: FloatArray) -> FloatArray:
    """Loop's vertex weight beta(n) = (5/8 - (3/8 + cos(2 pi/n)/4)^2) / n (n >= 1)."""
    n = np.maximum(np.asarray(n, dtype=np.float64), 1.0)
    return (0.625 - (0.375 + 0.25 * np.cos(2.0 * np.pi / n)) ** 2) / n


def require_triangles(topo: Topology, name: str = "mesh") -> None:
    """Raise EnvshadeError naming the first non-triangle face."""
    sizes = topo.face_sizes
    if np.any(sizes != 3):
        f = int(np.argmax(sizes != 3))
        raise EnvshadeError(
            f"{name}: Loop subdivision needs triangles, but face {f} has {int(sizes[f])} "
            "corners (use the catmull-clark scheme or triangulate first)"
        )


def refine_loop(topo: Topology, sharp: Sharpness, crease_rule: str = "uniform") -> Refinement:
    """One Loop step: see the module docstring for the masks."""
    require_triangles(topo)
    V, E = topo.n_vertices, topo.n_edges
    ev = topo.edge_verts
    ends = sp.csr_matrix(
        (np.ones(2 * E), (np.repeat(np.arange(E), 2), ev.reshape(-1))), shape=(E, V)
    )
    opp_vertex = topo.he_dst[topo.he_next]  # third corner of each half-edge's triangle
    opp = sp.csr_matrix((np.ones(topo.n_halfedges), (topo.he_edge, opp_vertex)), shape=(E, V))
    w = np.clip(sharp.edges, 0.0, 1.0)
    inner = topo.edge_nfaces == 2
    ws = np.where(inner, 1.0 - w, 0.0)
    edge_rows = scale_rows(ends, ws * 0.375 + (1.0 - ws) * 0.5) + scale_rows(opp, ws * 0.125)
    n = topo.vertex_nedges.astype(np.float64)
    beta = loop_beta(n)
    smooth_v = sp.diags(1.0 - n * beta, format="csr") + scale_rows(topo.vertex_adjacency(), beta)
    child_of_edge = V + np.arange(E, dtype=np.int64)
    ces, pairs, vals, cvs = child_sharpness(topo, sharp, crease_rule, child_of_edge)
    vert_rows = vertex_blend(topo, sharp, ces, cvs, sp.csr_matrix(smooth_v))
    S = sp.vstack([vert_rows, edge_rows], format="csr")
    S.eliminate_zeros()
    tri = topo.face_indices.reshape(-1, 3)
    e = (V + topo.he_edge).reshape(-1, 3)  # edges ab, bc, ca of each triangle
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, bc, ca = e[:, 0], e[:, 1], e[:, 2]
    faces = np.stack(
        [
            np.stack([a, ab, ca], 1),
            np.stack([ab, b, bc], 1),
            np.stack([ca, bc, c], 1),
            np.stack([ab, bc, ca], 1),
        ],
        axis=1,
    ).reshape(-1)
    n_child = V + E
    offsets = np.arange(len(faces) // 3 + 1, dtype=np.int64) * 3
    child_vs = np.concatenate([cvs, np.zeros(E)])
    return S, faces, offsets, n_child, pairs, vals, child_vs, None
