"""Mesh analysis: boundaries, manifoldness, components, Euler characteristic, self-intersections.

:func:`analyze` answers "is this a watertight solid, and if not, why": boundary loops with their
lengths, non-manifold edges and vertices, inconsistently oriented edges, degenerate faces,
connected components, Euler characteristic and genus, and intersecting triangle pairs.
:func:`~envshade.geom.teapot_report.teapot_report` applies it to
:func:`~envshade.geom.teapot.teapot` and names the flaws of Newell's data: the lid gap, the
open spout, and the handle and spout pushed into the body.

Everything is vectorized: edges by sorting keys, loops and components by sparse-graph
connected components, intersections by a hierarchical uniform-grid broad phase over triangle
bounding boxes and an exact segment-triangle narrow phase (Möller & Trumbore 1997) on all six
edges of each candidate pair; inside tests by the generalized winding number (Jacobson et al.
2013, solid angles by Van Oosterom & Strackee 1983).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import connected_components

from ..checks import as_instance
from .mesh import Mesh

__all__ = [
    "BoundaryLoop",
    "Component",
    "MeshReport",
    "analyze",
    "self_intersections",
    "winding_number",
    "point_triangle_distance",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass
class BoundaryLoop:
    """A closed chain of boundary edges."""

    vertices: list[int]
    n_edges: int
    length: float
    centroid: list[float]
    radius: float  #: mean distance of its vertices from the centroid
    component: int
    name: str = ""


@dataclass
class Component:
    """An edge-connected set of faces.

    ``closed``: no boundary edge; ``manifold``: no non-manifold edge and no vertex with more
    than one fan of the component's faces. ``genus`` (2 - euler) / 2 is given only for closed
    manifold components (None otherwise: it is not a genus there).
    """

    n_faces: int
    n_vertices: int
    euler: int
    boundary_loops: int
    genus: float | None
    closed: bool
    bounds: list[list[float]]
    name: str = ""
    manifold: bool = True


@dataclass
class MeshReport:
    """Result of :func:`analyze` (``to_dict`` gives the JSON form)."""

    n_vertices: int
    n_faces: int
    n_edges: int
    watertight: bool
    boundary_loops: list[BoundaryLoop]
    nonmanifold_edges: list[list[int]]
    nonmanifold_vertices: list[int]
    misoriented_edges: list[list[int]]
    degenerate_faces: list[int]
    components: list[Component]
    euler: int
    genus: float | None  #: sum over the components when every one is closed and manifold
    self_intersections: list[list[int]]
    notes: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def summary(self) -> str:
        """A human-readable multi-line report."""
        lines = [
            f"{self.n_vertices} vertices, {self.n_edges} edges, {self.n_faces} faces",
            f"watertight: {'yes' if self.watertight else 'no'}",
            f"euler characteristic: {self.euler}, genus: {_genus_text(self.genus)}"
            + (" (given for closed manifold components only)" if self.genus is None else ""),
            f"components: {len(self.components)}",
        ]
        for i, c in enumerate(self.components):
            nm = f" ({c.name})" if c.name else ""
            lines.append(
                f"  [{i}]{nm}: {c.n_faces} faces, {c.boundary_loops} boundary loops, "
                f"euler {c.euler}, genus {_genus_text(c.genus)}, "
                f"{'closed' if c.closed else 'open'}{'' if c.manifold else ', non-manifold'}"
            )
        lines.append(f"boundary loops: {len(self.boundary_loops)}")
        for i, b in enumerate(self.boundary_loops):
            nm = f" ({b.name})" if b.name else ""
            cen = ", ".join(f"{x:.3f}" for x in b.centroid)
            lines.append(
                f"  [{i}]{nm}: {b.n_edges} edges, length {b.length:.4f}, centre ({cen}), "
                f"radius {b.radius:.4f}, component {b.component}"
            )
        lines.append(f"non-manifold edges: {len(self.nonmanifold_edges)}")
        nv = self.nonmanifold_vertices
        shown = ", ".join(map(str, nv[:10])) + (", ..." if len(nv) > 10 else "")
        lines.append(f"non-manifold vertices: {len(nv)}" + (f" ({shown})" if nv else ""))
        lines.append(f"inconsistently oriented edges: {len(self.misoriented_edges)}")
        lines.append(f"degenerate faces: {len(self.degenerate_faces)}")
        lines.append(f"self-intersecting triangle pairs: {len(self.self_intersections)}")
        for k, v in self.notes.items():
            lines.append(f"{k}: {v}")
        return "\n".join(lines)


def _genus_text(g: float | None) -> str:
    return "n/a" if g is None else f"{g:g}"


def _halfedges(mesh: Mesh) -> tuple[IntArray, IntArray, IntArray]:
    idx = mesh.face_indices
    off = mesh.face_offsets
    sizes = np.diff(off)
    face = np.repeat(np.arange(len(sizes), dtype=np.int64), sizes)
    h = np.arange(len(idx))
    nxt = np.where(h + 1 == off[1:][face], off[:-1][face], h + 1)
    return idx, idx[nxt], face


def winding_number(points: FloatArray, tri_points: FloatArray, chunk: int = 32) -> FloatArray:
    """Generalized winding number (m,) of points (m, 3) w.r.t. triangles (t, 3, 3)."""
    pts = np.asarray(points, dtype=np.float64)
    out = np.zeros(len(pts))
    for s in range(0, len(pts), chunk):  # chunks of points, vectorized over triangles
        p = pts[s : s + chunk, None, None, :]
        d = tri_points[None] - p  # (m, t, 3, 3)
        ln = np.linalg.norm(d, axis=-1)
        a, b, c = d[..., 0, :], d[..., 1, :], d[..., 2, :]
        la, lb, lc = ln[..., 0], ln[..., 1], ln[..., 2]
        det = np.einsum("mtx,mtx->mt", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("mtx,mtx->mt", a, b) * lc
            + np.einsum("mtx,mtx->mt", b, c) * la
            + np.einsum("mtx,mtx->mt", c, a) * lb
        )
        out[s : s + chunk] = np.arctan2(det, den).sum(axis=1) / (2.0 * np.pi)
    return out


def point_triangle_distance(p: FloatArray, tri: FloatArray) -> FloatArray:
    """Distance from points p (m, 3) to triangles tri (m, 3, 3), pairwise (Ericson 2005, 5.1.5)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    with np.errstate(divide="ignore", invalid="ignore"):
        den = va + vb + vc
        v = np.where(den != 0, vb / den, 0.0)
        w = np.where(den != 0, vc / den, 0.0)
        q = a + ab * v[:, None] + ac * w[:, None]  # interior
        # Regions, later assignments taking precedence in reverse priority.
        t_bc = np.clip((d4 - d3) / ((d4 - d3) + (d5 - d6)), 0, 1)
        q = np.where(
            ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0))[:, None], b + t_bc[:, None] * (c - b), q
        )
        t_ac = np.clip(d2 / (d2 - d6), 0, 1)
        q = np.where(((vb <= 0) & (d2 >= 0) & (d6 <= 0))[:, None], a + t_ac[:, None] * ac, q)
        t_ab = np.clip(d1 / (d1 - d3), 0, 1)
        q = np.where(((vc <= 0) & (d1 >= 0) & (d3 <= 0))[:, None], a + t_ab[:, None] * ab, q)
        q = np.where(((d6 >= 0) & (d5 <= d6))[:, None], c, q)
        q = np.where(((d3 >= 0) & (d4 <= d3))[:, None], b, q)
        q = np.where(((d1 <= 0) & (d2 <= 0))[:, None], a, q)
    return np.linalg.norm(p - q, axis=1)


def _segments_hit(p0: FloatArray, p1: FloatArray, tri: FloatArray, eps: float) -> NDArray[np.bool_]:
    """Segments p0-p1 (k, 3) properly crossing triangles (k, 3, 3) (Möller-Trumbore)."""
    d = p1 - p0
    e1 = tri[:, 1] - tri[:, 0]
    e2 = tri[:, 2] - tri[:, 0]
    pv = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, pv)
    ok = np.abs(det) > eps
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = p0 - tri[:, 0]
    u = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    v = np.einsum("ij,ij->i", d, qv) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    return ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0) & (t <= 1)


def _grid_pairs(lo: FloatArray, hi: FloatArray, max_cells: int = 64) -> IntArray:
    """Candidate pairs (k, 2), i < j, of boxes (lo, hi each (t, 3)) sharing a uniform-grid cell.

    The cell size is the median box extent, so a typical box covers a few cells; a box
    covering more than ``max_cells`` cells gets a coarser cell size of its own level (cells
    double per level) and is tested against every box at its and finer levels through the
    coarse cells, so huge triangles do not make the search quadratic.
    """
    t = len(lo)
    ext = (hi - lo).max(axis=1)
    h0 = float(np.median(ext)) or float(ext.max()) or 1.0
    # Level of each box: the smallest cell size 2^L h0 at which it covers <= max_cells cells.
    level = np.zeros(t, dtype=np.int64)
    while True:
        hl = h0 * 2.0 ** level[:, None]
        span = np.floor(hi / hl) - np.floor(lo / hl) + 1
        over = span.prod(axis=1) > max_cells
        if not over.any():
            break
        level[over] += 1
    out = []
    origin = lo.min(axis=0)
    for lv in np.unique(level).tolist():  # a few levels: boxes at level lv vs levels <= lv
        h = h0 * 2.0**lv
        members = np.flatnonzero(level <= lv)
        a = np.floor((lo[members] - origin) / h).astype(np.int64)
        b = np.floor((hi[members] - origin) / h).astype(np.int64)
        span = b - a + 1
        cnt = span.prod(axis=1)
        rep = np.repeat(np.arange(len(members)), cnt)
        local = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        sx, sy = span[rep, 0], span[rep, 1]
        cx = a[rep, 0] + local % sx
        cy = a[rep, 1] + (local // sx) % sy
        cz = a[rep, 2] + local // (sx * sy)
        big = int(max(cx.max(), cy.max(), cz.max())) + 1
        key = (cx * big + cy) * big + cz
        order = np.argsort(key, kind="stable")
        key, tri_id = key[order], members[rep[order]]
        top = level[tri_id] == lv
        starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
        sizes = np.diff(np.r_[starts, len(key)])
        gstart = np.repeat(starts, sizes)
        pos = np.arange(len(key))
        # Pair each entry with the later entries of its cell; keep pairs with a box of level lv.
        npart = gstart + np.repeat(sizes, sizes) - pos - 1
        first = np.repeat(pos, npart)
        second = (
            first + 1 + (np.arange(int(npart.sum())) - np.repeat(np.cumsum(npart) - npart, npart))
        )
        keep = top[first] | top[second]
        first, second = first[keep], second[keep]
        i, j = tri_id[first], tri_id[second]
        # Report each pair once: in the cell holding the corner max(lo_i, lo_j) of the overlap.
        m = np.floor((np.maximum(lo[i], lo[j]) - origin) / h).astype(np.int64)
        once = ((m[:, 0] * big + m[:, 1]) * big + m[:, 2]) == key[first]
        i, j = i[once], j[once]
        out.append(np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1))
    pairs = np.concatenate(out)
    return pairs[pairs[:, 0] != pairs[:, 1]]


def self_intersections(vertices: FloatArray, tris: IntArray) -> IntArray:
    """(k, 2) sorted pairs of triangles that intersect and share no vertex.

    Broad phase: a hierarchical uniform grid over the triangles' bounding boxes
    (:func:`_grid_pairs`), then a box-overlap test; narrow phase: an edge of one triangle
    crosses the other (exact for non-coplanar pairs; coplanar overlaps are not reported).
    """
    v = np.asarray(vertices, dtype=np.float64)
    t = np.asarray(tris, dtype=np.int64)
    if len(t) < 2:
        return np.zeros((0, 2), np.int64)
    P = v[t]
    lo, hi = P.min(axis=1), P.max(axis=1)
    pairs = _grid_pairs(lo, hi)
    if len(pairs) == 0:
        return np.zeros((0, 2), np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    keep = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    i, j = i[keep], j[keep]
    shared = np.any(t[i][:, :, None] == t[j][:, None, :], axis=(1, 2))
    i, j = i[~shared], j[~shared]
    scale = float(np.ptp(v, axis=0).max()) if len(v) else 1.0
    eps = 1e-14 * scale**2
    hit = np.zeros(len(i), dtype=bool)
    for a, b in ((i, j), (j, i)):  # edges of a against triangle b: six segment tests
        for k in range(3):
            hit |= _segments_hit(P[a, k], P[a, (k + 1) % 3], P[b], eps)
    out = np.stack([np.minimum(i, j), np.maximum(i, j)], axis=1)[hit]
    return out[np.lexsort((out[:, 1], out[:, 0]))]


def analyze(mesh: Mesh, intersections: bool = True) -> MeshReport:
    """Topological and geometric health of ``mesh`` (see :class:`MeshReport`)."""
    as_instance("mesh", mesh, Mesh, "build one with envshade.Mesh(vertices, faces)")
    V = mesh.n_vertices
    src, dst, face = _halfedges(mesh)
    F = mesh.n_faces
    key = np.minimum(src, dst) * V + np.maximum(src, dst)
    ukey, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    ev = np.stack([ukey // V, ukey % V], axis=1)
    E = len(ukey)
    # Orientation: an edge with two faces should be traversed once each way.
    fwd = np.bincount(inv, weights=(src < dst).astype(float), minlength=E)
    mis = (cnt == 2) & (fwd != 1)
    bnd_e = cnt == 1
    nonman_e = cnt > 2
    # Non-manifold vertices: more than one edge-connected fan of corners around the vertex.
    H = len(src)
    order = np.argsort(inv, kind="stable")
    firstpos = np.concatenate([[0], np.cumsum(cnt)[:-1]])
    lab = _corner_fans(mesh, src, face, ev, cnt, order, firstpos)
    fans = np.bincount(np.unique(src * (V + 1) + lab) // (V + 1), minlength=V)
    nonman_v = np.flatnonzero(fans > 1)
    fan_key, fan_first = np.unique(src * H + lab, return_index=True)  # one entry per fan
    used = np.zeros(V, dtype=bool)
    used[src] = True
    tri_all = mesh.triangles()
    tri_face = np.repeat(np.arange(F), mesh.face_sizes - 2)
    degenerate = _degenerate_faces(mesh, src, dst, face, tri_all, tri_face, used)
    # Components: faces connected through shared edges (a vertex contact does not join).
    comp_of_face = _face_components(mesh)
    ecomp = comp_of_face[face[order[firstpos]]]  # component of each edge's first face
    loops = _boundary_loops(mesh, ev[bnd_e], ecomp[bnd_e])
    # Non-manifold in a component: an edge of more than two faces, or a vertex with more than
    # one fan of that component's faces (a fan's faces share edges: one component).
    fan_comp = comp_of_face[face[fan_first]]
    cv_key, cv_fans = np.unique(fan_comp * V + fan_key // H, return_counts=True)
    bad = np.concatenate([cv_key[cv_fans > 1] // V, ecomp[nonman_e]])
    components = _components(mesh, src, face, comp_of_face, ecomp, ecomp[bnd_e], loops, bad)
    chi_all = int(used.sum() - E + F)
    pairs = np.zeros((0, 2), np.int64)
    if intersections and len(tri_all):
        tp = self_intersections(mesh.vertices, tri_all)
        fp = tri_face[tp]
        fp = fp[fp[:, 0] != fp[:, 1]]
        pairs = np.unique(np.sort(fp, axis=1), axis=0) if len(fp) else fp
    watertight = bool(
        not bnd_e.any() and not nonman_e.any() and not len(nonman_v) and not mis.any()
    )
    return MeshReport(
        n_vertices=V,
        n_faces=F,
        n_edges=E,
        watertight=watertight,
        boundary_loops=loops,
        nonmanifold_edges=ev[nonman_e].tolist(),
        nonmanifold_vertices=nonman_v.tolist(),
        misoriented_edges=ev[mis].tolist(),
        degenerate_faces=degenerate.tolist(),
        components=components,
        euler=chi_all,
        genus=_total_genus(components),
        self_intersections=pairs.tolist(),
    )


def _corner_fans(
    mesh: Mesh,
    src: IntArray,
    face: IntArray,
    ev: IntArray,
    cnt: IntArray,
    order: IntArray,
    firstpos: IntArray,
) -> IntArray:
    """(H,) label of the fan of each corner (half-edge h's corner at src[h]).

    Corners of one vertex that share an edge are joined: corner h is paired with the corner at
    src of the other half-edge of edge(h) or edge(prev h), half-edges grouped by edge.
    """
    H = len(src)
    h = np.arange(H)
    two = np.flatnonzero(cnt == 2)
    ha, hb = order[firstpos[two]], order[firstpos[two] + 1]
    # Corner at vertex x in the face of half-edge q: q itself if src[q]==x, else next(q).
    off = mesh.face_offsets
    nxt = np.where(h + 1 == off[1:][face], off[:-1][face], h + 1)

    def corner_at(q: IntArray, x: IntArray) -> IntArray:
        return np.where(src[q] == x, q, nxt[q])

    ra, rb = [], []
    for x in (ev[two, 0], ev[two, 1]):
        ra.append(corner_at(ha, x))
        rb.append(corner_at(hb, x))
    ra_a, rb_a = np.concatenate(ra), np.concatenate(rb)
    g = sp.coo_matrix((np.ones(len(ra_a)), (ra_a, rb_a)), shape=(H, H))
    _, lab = connected_components(g, directed=False)
    return lab.astype(np.int64)


def _degenerate_faces(
    mesh: Mesh,
    src: IntArray,
    dst: IntArray,
    face: IntArray,
    tri_all: IntArray,
    tri_face: IntArray,
    used: NDArray[np.bool_],
) -> IntArray:
    """Faces with repeated corners or (near) zero area."""
    V, F = mesh.n_vertices, mesh.n_faces
    p = mesh.vertices[tri_all]
    area2 = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    farea = np.bincount(tri_face, weights=area2, minlength=F)
    scale = float(np.ptp(mesh.vertices[used], axis=0).max()) if used.any() else 1.0
    rep = np.bincount(face[src == dst], minlength=F) > 0
    fk = face * (V + 1) + src
    dup = np.bincount(face[np.flatnonzero(np.diff(np.sort(fk)) == 0)], minlength=F) > 0
    return np.flatnonzero(rep | dup | (farea <= 1e-14 * scale**2))


def _boundary_loops(mesh: Mesh, bev: IntArray, bcomp: IntArray) -> list[BoundaryLoop]:
    """Boundary edges (k, 2) of components ``bcomp`` (k,) grouped into loops by connectivity.

    The nodes are (component, vertex) pairs, so two components that touch at a vertex (a
    bowtie) keep their loops apart.
    """
    V = mesh.n_vertices
    nodes, node_of = np.unique(np.concatenate([bcomp * V + bev[:, 0], bcomp * V + bev[:, 1]]),
                               return_inverse=True)  # fmt: skip
    na, nb = node_of[: len(bev)], node_of[len(bev) :]
    gb = sp.coo_matrix((np.ones(len(bev)), (na, nb)), shape=(len(nodes), len(nodes)))
    n_loops, blab = connected_components(gb, directed=False) if len(nodes) else (0, nodes)
    loop_of_edge = blab[na]
    elen = np.linalg.norm(mesh.vertices[bev[:, 0]] - mesh.vertices[bev[:, 1]], axis=1)
    loop_len = np.bincount(loop_of_edge, weights=elen, minlength=n_loops)
    loop_ne = np.bincount(loop_of_edge, minlength=n_loops)
    loops: list[BoundaryLoop] = []
    for li in range(n_loops):  # one entry per loop (few): report assembly only
        vs = np.unique(nodes[blab == li] % V)
        pts = mesh.vertices[vs]
        cen = pts.mean(axis=0)
        loops.append(
            BoundaryLoop(
                vertices=vs.tolist(),
                n_edges=int(loop_ne[li]),
                length=float(loop_len[li]),
                centroid=cen.tolist(),
                radius=float(np.linalg.norm(pts - cen, axis=1).mean()),
                component=int(bcomp[np.argmax(loop_of_edge == li)]),
            )
        )
    return loops


def _components(
    mesh: Mesh,
    src: IntArray,
    face: IntArray,
    comp_of_face: IntArray,
    ecomp: IntArray,
    bcomp: IntArray,
    loops: list[BoundaryLoop],
    bad: IntArray,
) -> list[Component]:
    """Per component: sizes, Euler characteristic, loops, closed, manifold (not in ``bad``)
    and the genus (2 - euler) / 2 of the closed manifold ones."""
    V = mesh.n_vertices
    C = int(comp_of_face.max()) + 1 if len(comp_of_face) else 0
    cvkey = np.unique(comp_of_face[face] * (V + 1) + src)
    vc = np.bincount(cvkey // (V + 1), minlength=C)
    ec = np.bincount(ecomp, minlength=C)
    fc = np.bincount(comp_of_face, minlength=C)
    bc = np.bincount([lp.component for lp in loops], minlength=C) if loops else np.zeros(C, int)
    open_c = np.bincount(bcomp, minlength=C) > 0
    bad_c = np.zeros(C, dtype=bool)
    bad_c[bad] = True
    components = []
    for c in range(C):  # per component (few)
        chi = int(vc[c] - ec[c] + fc[c])
        cv = mesh.vertices[cvkey[cvkey // (V + 1) == c] % (V + 1)]
        closed_manifold = not open_c[c] and not bad_c[c]
        components.append(
            Component(
                n_faces=int(fc[c]),
                n_vertices=int(vc[c]),
                euler=chi,
                boundary_loops=int(bc[c]),
                genus=(2 - chi) / 2 if closed_manifold else None,
                closed=not bool(open_c[c]),
                bounds=[cv.min(axis=0).tolist(), cv.max(axis=0).tolist()],
                manifold=not bool(bad_c[c]),
            )
        )
    return components


def _total_genus(components: list[Component]) -> float | None:
    """Sum of the components' genera when every component is closed and manifold."""
    if not components or any(c.genus is None for c in components):
        return None
    return float(sum(c.genus or 0.0 for c in components))


def _face_components(mesh: Mesh) -> IntArray:
    """(F,) component label of each face; faces sharing an edge are connected."""
    src, dst, face = _halfedges(mesh)
    V = mesh.n_vertices
    key = np.minimum(src, dst) * V + np.maximum(src, dst)
    _, inv = np.unique(key, return_inverse=True)
    inv = inv.reshape(-1)
    g = sp.coo_matrix((np.ones(len(src)), (face, inv)), shape=(mesh.n_faces, int(inv.max()) + 1))
    g = g.tocsr()
    _, lab = connected_components(sp.bmat([[None, g], [g.T, None]]), directed=False)
    _, out = np.unique(lab[: mesh.n_faces], return_inverse=True)
    return out.reshape(-1).astype(np.int64)
