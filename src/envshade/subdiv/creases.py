"""Sharpness: edge creases, vertex corners, decay and vertex classification (OpenSubdiv's Sdc).

Semantics follow OpenSubdiv's ``Sdc::Crease`` (after DeRose, Kass & Truong 1998, "Subdivision
surfaces in character animation"):

* sharpness 0 is smooth, ``>= 10`` (:data:`INFINITE`) is infinitely sharp, values in between are
  semi-sharp: a semi-sharp feature is refined with the sharp rules while its sharpness is
  ``>= 1`` and decays by one per level;
* decay is ``uniform`` (``s - 1``) or ``chaikin`` (each child edge at vertex v takes
  ``0.75 s + 0.25 avg`` of the other semi-sharp edges at v, minus one);
* boundary edges are infinitely sharp; with ``edge-and-corner`` boundary interpolation a boundary
  vertex with a single incident face is an infinitely sharp corner; non-manifold vertices are
  made corners;
* a vertex is *smooth* with no sharp incident edge, a *dart* with one, a *crease* with two and a
  *corner* with more or with a positive vertex sharpness;
* where the rule changes between a parent vertex and its child (a feature decays to 0) the
  child's position is the blend ``w * parent_rule + (1 - w) * child_rule`` with ``w`` the mean
  parent sharpness of the features that become smooth (clamped to 1); an edge vertex of a
  semi-sharp edge of sharpness ``s < 1`` blends ``s * sharp + (1 - s) * smooth``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..checks import as_array
from ..errors import EnvshadeError
from .topology import Topology

__all__ = [
    "INFINITE",
    "SMOOTH",
    "DART",
    "CREASE",
    "CORNER",
    "Boundary",
    "CreaseRule",
    "Sharpness",
    "edge_sharpness_from_pairs",
    "vertex_sharpness_from_map",
    "crease_angle_sharpness",
    "apply_boundary_rules",
    "decay_edge_sharpness",
    "decay_vertex_sharpness",
    "vertex_rules",
    "vertex_rule_weights",
]

FloatArray = NDArray[np.float64]
INFINITE = 10.0
SMOOTH, DART, CREASE, CORNER = 0, 1, 2, 3
Boundary = Literal["edge-only", "edge-and-corner"]
CreaseRule = Literal["uniform", "chaikin"]
BOUNDARIES = ("edge-only", "edge-and-corner")
CREASE_RULES = ("uniform", "chaikin")


@dataclass(frozen=True, eq=False)
class Sharpness:
    """Sharpness of one level: ``edges`` (E,) and ``vertices`` (V,), values in [0, 10]."""

    edges: FloatArray
    vertices: FloatArray


def _clip(s: FloatArray) -> FloatArray:
    return np.clip(np.asarray(s, dtype=np.float64), 0.0, INFINITE)


def edge_sharpness_from_pairs(
    topo: Topology, creases: Mapping[tuple[int, int], float] | None, name: str = "mesh"
) -> FloatArray:
    """(E,) edge sharpness from ``{(v0, v1): s}``; an unknown pair raises EnvshadeError."""
    out = np.zeros(topo.n_edges)
    if creases is None:
        return out
    if not isinstance(creases, Mapping):
        got = type(creases).__name__
        raise TypeError(f"creases must be a mapping {{(v0, v1): sharpness}}, not {got}")
    if not creases:
        return out
    pairs = as_array("crease edges", list(creases.keys()), dtype=np.int64)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise EnvshadeError(f"{name}: crease keys must be vertex pairs (v0, v1)")
    vals = as_array("crease sharpness", list(creases.values()), shape=(None,), finite=False)
    if np.any(~np.isfinite(vals)) or np.any(vals < 0):
        raise EnvshadeError(f"{name}: crease sharpness must be finite and >= 0")
    if np.any((pairs < 0) | (pairs >= topo.n_vertices)):
        bad = pairs[np.any((pairs < 0) | (pairs >= topo.n_vertices), axis=1)][0]
        raise EnvshadeError(f"{name}: crease ({bad[0]}, {bad[1]}) refers to a missing vertex")
    e = topo.find_edges(pairs[:, 0], pairs[:, 1])
    if np.any(e < 0):
        bad = pairs[np.argmax(e < 0)]
        raise EnvshadeError(f"{name}: crease ({bad[0]}, {bad[1]}) is not an edge of the mesh")
    np.maximum.at(out, e, _clip(vals))
    return out


def vertex_sharpness_from_map(
    n_vertices: int, corners: Mapping[int, float] | None, name: str = "mesh"
) -> FloatArray:
    """(V,) vertex sharpness from ``{v: s}``."""
    out = np.zeros(n_vertices)
    if corners is None:
        return out
    if not isinstance(corners, Mapping):
        raise TypeError(f"corners must be a mapping {{v: sharpness}}, not {type(corners).__name__}")
    if not corners:
        return out
    v = as_array("corner vertices", list(corners.keys()), shape=(None,), dtype=np.int64)
    s = as_array("corner sharpness", list(corners.values()), shape=(None,), finite=False)
    if np.any((v < 0) | (v >= n_vertices)):
        raise EnvshadeError(
            f"{name}: corner vertex {int(v[(v < 0) | (v >= n_vertices)][0])} "
            f"is outside 0..{n_vertices - 1}"
        )
    if np.any(~np.isfinite(s)) or np.any(s < 0):
        raise EnvshadeError(f"{name}: corner sharpness must be finite and >= 0")
    np.maximum.at(out, v, _clip(s))
    return out


def crease_angle_sharpness(topo: Topology, vertices: FloatArray, angle_deg: float) -> FloatArray:
    """(E,) infinitely sharp edges where the dihedral angle between face normals > angle_deg."""
    from ..geom.mesh import face_normals

    fn = face_normals(vertices, topo.face_indices, topo.face_offsets)
    inner = topo.edge_nfaces == 2
    f0 = topo.he_face[topo.edge_he[:, 0]]
    f1 = topo.he_face[np.maximum(topo.edge_he[:, 1], 0)]
    cosang = np.einsum("ex,ex->e", fn[f0], fn[f1])
    sharp = inner & (cosang < np.cos(np.radians(angle_deg)))
    return np.where(sharp, INFINITE, 0.0)


def apply_boundary_rules(topo: Topology, sharp: Sharpness, boundary: str) -> Sharpness:
    """Boundary edges infinitely sharp; corners (edge-and-corner) and non-manifold vertices too."""
    if boundary not in BOUNDARIES:
        raise EnvshadeError(f"boundary must be one of {', '.join(BOUNDARIES)}, got {boundary!r}")
    es = np.where(topo.boundary_edges, INFINITE, sharp.edges)
    vs = sharp.vertices.copy()
    if boundary == "edge-and-corner":
        corner = (topo.vertex_nfaces == 1) & (topo.vertex_nedges == 2)
        vs[corner] = INFINITE
    vs[~topo.vertex_manifold] = INFINITE
    return Sharpness(es, vs)


def _decrement(s: FloatArray) -> FloatArray:
    return np.where(s >= INFINITE, INFINITE, np.maximum(s - 1.0, 0.0))


def decay_vertex_sharpness(vs: FloatArray) -> FloatArray:
    """Child vertex sharpness: ``s - 1`` (floored at 0), infinite stays infinite."""
    return _decrement(vs)


def decay_edge_sharpness(topo: Topology, es: FloatArray, rule: str) -> FloatArray:
    """(E, 2) sharpness of the two child edges of every edge, at edge_verts[:, 0] and [:, 1].

    ``uniform``: ``s - 1``. ``chaikin`` (OpenSubdiv's ``SubdivideEdgeSharpnessAtVertex``): at an
    end vertex with other semi-sharp edges of mean sharpness a, ``0.75 s + 0.25 a - 1``.
    """
    if rule not in CREASE_RULES:
        raise EnvshadeError(f"crease rule must be one of {', '.join(CREASE_RULES)}, got {rule!r}")
    if rule == "uniform":
        d = _decrement(es)
        return np.stack([d, d], axis=1)
    semi = (es > 0) & (es < INFINITE)
    ev = topo.edge_verts
    n = topo.n_vertices
    ssum = np.bincount(ev.reshape(-1), weights=np.repeat(np.where(semi, es, 0.0), 2), minlength=n)
    scnt = np.bincount(ev.reshape(-1), weights=np.repeat(semi.astype(float), 2), minlength=n)
    out = np.empty((topo.n_edges, 2))
    for j in range(2):  # the two ends, vectorized over edges
        v = ev[:, j]
        others = scnt[v] - semi
        avg = np.divide(
            ssum[v] - np.where(semi, es, 0.0), others, out=np.zeros_like(es), where=others > 0
        )
        blended = np.where(others > 0, 0.75 * es + 0.25 * avg, es)
        out[:, j] = np.where(semi, _decrement(blended), np.where(es >= INFINITE, INFINITE, 0.0))
    return out


def vertex_rules(topo: Topology, edge_end_sharp: FloatArray, vs: FloatArray) -> NDArray[np.int64]:
    """(V,) SMOOTH/DART/CREASE/CORNER from sharpness of incident edges and of the vertex.

    edge_end_sharp : (E, 2) sharpness of each edge as seen from each of its two end vertices
    """
    ev = topo.edge_verts
    cnt = np.bincount(
        ev.reshape(-1),
        weights=(edge_end_sharp > 0).reshape(-1).astype(float),
        minlength=topo.n_vertices,
    ).astype(np.int64)
    rule = np.minimum(cnt, 3)
    rule[vs > 0] = CORNER
    return rule


def vertex_rule_weights(
    topo: Topology,
    es: FloatArray,
    vs: FloatArray,
    child_es: FloatArray,
    child_vs: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, NDArray[np.int64], NDArray[np.int64]]:
    """Per-vertex weights of the four vertex masks for one refinement step.

    Returns ``(w_smooth, w_crease_parent, w_crease_child, w_corner, parent_rule, child_rule)``:
    the vertex-child's stencil is ``w_smooth * smooth + w_crease_parent * crease(parent sharp
    edges) + w_crease_child * crease(child sharp edges) + w_corner * identity`` (each (V,)).
    """
    n = topo.n_vertices
    pr = vertex_rules(topo, np.stack([es, es], axis=1), vs)
    cr = vertex_rules(topo, child_es, child_vs)
    # Fractional weight: mean parent sharpness of the features that become smooth.
    ev = topo.edge_verts
    trans = (es[:, None] > 0) & (child_es <= 0)
    tsum = np.bincount(
        ev.reshape(-1), weights=np.where(trans, es[:, None], 0.0).reshape(-1), minlength=n
    )
    tcnt = np.bincount(ev.reshape(-1), weights=trans.reshape(-1).astype(float), minlength=n)
    vt = (vs > 0) & (child_vs <= 0)
    tsum = tsum + np.where(vt, vs, 0.0)
    tcnt = tcnt + vt
    w = np.minimum(np.divide(tsum, tcnt, out=np.zeros(n), where=tcnt > 0), 1.0)
    ws = np.zeros(n)
    wcp = np.zeros(n)
    wcc = np.zeros(n)
    wk = np.zeros(n)
    smooth_parent = pr <= DART
    ws[smooth_parent] = 1.0
    same = ~smooth_parent & (pr == cr)
    wcp[same & (pr == CREASE)] = 1.0
    wk[same & (pr == CORNER)] = 1.0
    blend = ~smooth_parent & (pr != cr)
    wp = np.where(blend, w, 0.0)
    wc = np.where(blend, 1.0 - w, 0.0)
    wcp += np.where(pr == CREASE, wp, 0.0)
    wk += np.where(pr == CORNER, wp, 0.0)
    ws += np.where(cr <= DART, wc, 0.0)
    wcc += np.where(cr == CREASE, wc, 0.0)
    return ws, wcp, wcc, wk, pr, cr
