"""One Catmull-Clark refinement step as a sparse stencil matrix (Catmull & Clark 1978).

Masks are OpenSubdiv's ``Sdc::Scheme<SCHEME_CATMARK>``:

* face point: the average of the face's corners;
* edge point: smooth ``(a + b + f0 + f1) / 4`` (f = new face points), sharp ``(a + b) / 2``,
  semi-sharp ``s < 1`` the blend ``s * sharp + (1 - s) * smooth``;
* vertex point of valence n: smooth ``(n - 2)/n V + 1/n^2 sum(e_i) + 1/n^2 sum(f_i)``; crease
  ``3/4 V + 1/8 (e_a + e_b)`` over its two sharp edges; corner ``V``; with the fractional blend
  of :func:`~envshade.subdiv.creases.vertex_rule_weights` where the rule changes.

Child vertex order is OpenSubdiv's default (``orderVerticesFromFacesFirst = false``): the V
vertex points, then the F face points, then the E edge points (edges in
:class:`~envshade.subdiv.topology.Topology` order). Child face ``h`` is the quad at parent
corner ``h``: (vertex point, edge point of the corner's outgoing edge, face point, edge point of
the incoming edge), rotated by the corner's index for quad parents as OpenSubdiv does; child
edges are numbered as OpenSubdiv's ``Vtr::Refinement`` numbers them, so refined vertices and
faces come out in OpenSubdiv's order.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from .creases import Sharpness, decay_edge_sharpness, decay_vertex_sharpness, vertex_rule_weights
from .topology import Topology

__all__ = ["refine_catmark", "crease_matrix", "Refinement"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]

#: (stencil (n_child, n_parent) csr, child face indices, child face offsets, child vertex count,
#:  child sharp edge pairs (K, 2), their sharpness (K,), child vertex sharpness (n_child,),
#:  child edges in numbering order (E', 2) or None)
Refinement = tuple[
    sp.csr_matrix, IntArray, IntArray, int, IntArray, FloatArray, FloatArray, IntArray | None
]


def scale_rows(m: sp.spmatrix, w: FloatArray) -> sp.csr_matrix:
    """``diag(w) @ m`` without a sparse product (scales the csr data in place of a copy)."""
    out = sp.csr_matrix(m, copy=True)
    out.data *= np.repeat(np.asarray(w, dtype=np.float64), np.diff(out.indptr))
    return out


def crease_matrix(topo: Topology, edge_end_sharp: FloatArray) -> sp.csr_matrix:
    """(V, V) ``3/4 V + 1/8`` of each neighbour across an edge that is sharp at that vertex."""
    ev = topo.edge_verts
    m0 = edge_end_sharp[:, 0] > 0
    m1 = edge_end_sharp[:, 1] > 0
    rows = np.concatenate([ev[m0, 0], ev[m1, 1]])
    cols = np.concatenate([ev[m0, 1], ev[m1, 0]])
    n = topo.n_vertices
    adj = sp.csr_matrix((np.full(len(rows), 0.125), (rows, cols)), shape=(n, n))
    return adj + sp.identity(n, format="csr") * 0.75


def vertex_blend(
    topo: Topology,
    sharp: Sharpness,
    child_es: FloatArray,
    child_vs: FloatArray,
    smooth: sp.csr_matrix,
) -> sp.csr_matrix:
    """Vertex-point rows: the rule blend of smooth / crease / corner masks (both schemes)."""
    ws, wcp, wcc, wk, _, _ = vertex_rule_weights(
        topo, sharp.edges, sharp.vertices, child_es, child_vs
    )
    isolated = topo.vertex_nfaces == 0
    ws, wcp, wcc = (np.where(isolated, 0.0, w) for w in (ws, wcp, wcc))
    wk = np.where(isolated, 1.0, wk)
    es2 = np.stack([sharp.edges, sharp.edges], axis=1)
    out = scale_rows(smooth, ws) + sp.diags(wk, format="csr")
    if np.any(wcp):
        out = out + scale_rows(crease_matrix(topo, es2), wcp)
    if np.any(wcc):
        out = out + scale_rows(crease_matrix(topo, child_es), wcc)
    return sp.csr_matrix(out)


def child_sharpness(
    topo: Topology, sharp: Sharpness, crease_rule: str, child_of_edge: IntArray
) -> tuple[FloatArray, IntArray, FloatArray, FloatArray]:
    """Decayed sharpness: (E, 2) child edge sharpness, pairs (K, 2) and values of sharp child
    edges (vertex child i == parent vertex i), child vertex sharpness of the vertex points."""
    ces = decay_edge_sharpness(topo, sharp.edges, crease_rule)
    cvs = decay_vertex_sharpness(sharp.vertices)
    ev = topo.edge_verts
    pairs = []
    vals = []
    for j in range(2):  # the two halves of each edge
        m = ces[:, j] > 0
        pairs.append(np.stack([ev[m, j], child_of_edge[m]], axis=1))
        vals.append(ces[m, j])
    return ces, np.concatenate(pairs), np.concatenate(vals), cvs


def refine_catmark(topo: Topology, sharp: Sharpness, crease_rule: str = "uniform") -> Refinement:
    """One Catmull-Clark step on any polygon mesh: see the module docstring for the masks."""
    V, F, E = topo.n_vertices, topo.n_faces, topo.n_edges
    fp = topo.face_average()  # (F, V)
    ef = topo.edge_face_incidence()  # (E, F)
    ev = topo.edge_verts
    ends = sp.csr_matrix(
        (np.ones(2 * E), (np.repeat(np.arange(E), 2), ev.reshape(-1))), shape=(E, V)
    )
    w = np.clip(sharp.edges, 0.0, 1.0)
    nf = topo.edge_nfaces.astype(np.float64)
    # Smooth edge point: (a + b)/4 + (sum of the incident face points)/4.
    ws = np.where(nf == 2, 1.0 - w, 0.0)
    edge_rows = scale_rows(ends, 0.25 * ws + 0.5 * (1.0 - ws)) + scale_rows(ef @ fp, 0.25 * ws)
    # Smooth vertex point.
    n = topo.vertex_nedges.astype(np.float64)
    safe = np.maximum(n, 1.0)
    adj = topo.vertex_adjacency()
    vf = topo.vertex_face_incidence()
    smooth_v = sp.diags((safe - 2.0) / safe, format="csr") + scale_rows(
        adj + vf @ fp, 1.0 / safe**2
    )
    child_of_edge = V + F + np.arange(E, dtype=np.int64)
    ces, pairs, vals, cvs = child_sharpness(topo, sharp, crease_rule, child_of_edge)
    vert_rows = vertex_blend(topo, sharp, ces, cvs, sp.csr_matrix(smooth_v))
    S = sp.vstack([vert_rows, fp, edge_rows], format="csr")
    S.eliminate_zeros()
    # Child quads, one per parent corner.
    h = np.arange(topo.n_halfedges, dtype=np.int64)
    quads = np.stack(
        [
            topo.he_src,
            V + F + topo.he_edge,
            V + topo.he_face,
            V + F + topo.he_edge[topo.he_prev[h]],
        ],
        axis=1,
    )
    # OpenSubdiv rotates the child of a quad at corner j so the parent vertex is its corner j
    # (children of other polygons are not rotated).
    j = np.where(topo.face_sizes[topo.he_face] == 4, h - topo.face_offsets[topo.he_face], 0)
    quads = quads[h[:, None], (np.arange(4)[None, :] - j[:, None]) % 4]
    n_child = V + F + E
    child_vs = np.concatenate([cvs, np.zeros(F + E)])
    offsets = np.arange(len(quads) + 1, dtype=np.int64) * 4
    # OpenSubdiv's child edge numbering: one per parent corner (face point - edge point), then
    # two per parent edge, the half at the edge's first vertex (its first half-edge's start)
    # first.
    v0, v1 = topo.edge_ends[:, 0], topo.edge_ends[:, 1]
    ep = V + F + np.arange(E, dtype=np.int64)
    halves = np.stack([np.stack([ep, v0], 1), np.stack([ep, v1], 1)], axis=1).reshape(-1, 2)
    inner = np.stack([V + topo.he_face, V + F + topo.he_edge], axis=1)
    edge_order = np.concatenate([inner, halves])
    return S, quads.reshape(-1), offsets, n_child, pairs, vals, child_vs, edge_order
