"""Stencil tables: the topology work of subdivision done once, as sparse matrices per level.

Like OpenSubdiv's ``Far::StencilTable``: every refined vertex is a fixed linear combination of
the control vertices, so refining new positions, colours or uvs (anything per vertex, shape
(n, ...)) is a sequence of sparse matrix products and needs no topology work.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike, NDArray

from ..checks import as_choice, as_instance, as_int
from ..errors import EnvshadeError
from ..geom.mesh import Mesh
from ..limits import check_memory
from .catmull_clark import Refinement, refine_catmark
from .creases import (
    BOUNDARIES,
    CREASE_RULES,
    INFINITE,
    Sharpness,
    apply_boundary_rules,
    edge_sharpness_from_pairs,
    vertex_sharpness_from_map,
)
from .loop import refine_loop, require_triangles
from .topology import Topology, build_topology, topology_from_faces

__all__ = [
    "SCHEMES",
    "Level",
    "StencilTable",
    "build_stencils",
    "control_level",
    "extend",
    "levels_to_resolve",
    "refine",
]

SCHEMES = ("catmull-clark", "loop")
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class Level:
    """One level of a refinement hierarchy: faces, topology and (boundary-adjusted) sharpness.

    A refined level keeps its faces and the sharp child edges its parent produced; the topology
    tables and sharpness arrays are built on first use (the finest level of a table usually
    needs only its faces). Non-manifold vertices are inherited from the parent (vertex i of the
    parent is vertex i of the child; new vertices are manifold).
    """

    def __init__(
        self,
        topo: Topology | None = None,
        sharp: Sharpness | None = None,
        *,
        faces: tuple[IntArray, IntArray, int] | None = None,
        pending: tuple[IntArray, FloatArray, FloatArray, NDArray[np.bool_], str, IntArray | None]
        | None = None,
    ) -> None:
        self._topo = topo
        self._sharp = sharp
        if topo is not None:
            faces = (topo.face_indices, topo.face_offsets, topo.n_vertices)
        assert faces is not None
        self.face_indices, self.face_offsets, self._n = faces
        self._pending = pending

    @property
    def n_vertices(self) -> int:
        return int(self._n)

    @property
    def topo(self) -> Topology:
        if self._topo is None:
            order = self._pending[5] if self._pending is not None else None
            t = topology_from_faces(
                self.face_indices, self.face_offsets, self._n, check=False, edge_order=order
            )
            if self._pending is not None:
                t.__dict__["vertex_manifold"] = self._pending[3]  # inherited, see class doc
            self._topo = t
        return self._topo

    @property
    def sharp(self) -> Sharpness:
        if self._sharp is None:
            assert self._pending is not None
            pairs, vals, cvs, _, boundary, _ = self._pending
            topo = self.topo
            es = np.zeros(topo.n_edges)
            if len(pairs):
                es[topo.find_edges(pairs[:, 0], pairs[:, 1])] = vals
            self._sharp = apply_boundary_rules(topo, Sharpness(es, cvs), boundary)
        return self._sharp

    @property
    def max_semisharp(self) -> float:
        """Largest finite positive sharpness (edges or vertices); 0 when there is none."""
        s = np.concatenate([self.sharp.edges, self.sharp.vertices])
        s = s[(s > 0) & (s < INFINITE)]
        return float(s.max()) if s.size else 0.0


@dataclass(frozen=True, eq=False)
class StencilTable:
    """Refinement of a control mesh by ``levels`` steps.

    matrices : one csr (n_{k+1}, n_k) per step; ``levels[k]`` the topology of level k
    (``levels[-1]`` the refined mesh). :meth:`apply` maps (n_0, ...) control data to
    (n_levels, ...) refined data; :meth:`composed` is the single (n_L, n_0) matrix.
    """

    scheme: str
    matrices: list[sp.csr_matrix]
    levels: list[Level]
    crease_rule: str = "uniform"
    boundary: str = "edge-and-corner"
    _cache: dict[str, sp.csr_matrix] = field(default_factory=dict, repr=False)

    @property
    def n_control(self) -> int:
        return self.levels[0].n_vertices

    @property
    def n_refined(self) -> int:
        return self.levels[-1].n_vertices

    @property
    def final(self) -> Level:
        return self.levels[-1]

    def apply(self, data: ArrayLike) -> NDArray[np.float64]:
        """Refine per-vertex data (n_control, ...) -> (n_refined, ...), level by level."""
        x = np.asarray(data, dtype=np.float64)
        if x.shape[0] != self.n_control:
            raise EnvshadeError(
                f"stencils expect {self.n_control} control values, got {x.shape[0]}"
            )
        shape = x.shape[1:]
        x = x.reshape(len(x), -1)
        for m in self.matrices:
            x = m @ x
        return np.asarray(x).reshape((-1, *shape))

    def composed(self) -> sp.csr_matrix:
        """The (n_refined, n_control) product of all levels' matrices (computed once)."""
        if "all" not in self._cache:
            m = sp.identity(self.n_control, format="csr")
            for s in self.matrices:
                m = sp.csr_matrix(s @ m)
            self._cache["all"] = m
        return self._cache["all"]

    def faces(self) -> tuple[IntArray, IntArray]:
        """CSR faces (indices, offsets) of the refined mesh."""
        return self.final.face_indices, self.final.face_offsets

    def mesh(self, vertices: ArrayLike, **extra: ArrayLike | None) -> Mesh:
        """The refined Mesh for control ``vertices`` (extra per-vertex arrays refined too)."""
        idx, off = self.faces()
        faces = idx.reshape(-1, int(off[1] - off[0])) if _uniform(off) else np.split(idx, off[1:-1])
        kw = {k: (None if v is None else self.apply(v)) for k, v in extra.items()}
        return Mesh(self.apply(vertices), faces, **kw)


def _uniform(off: IntArray) -> bool:
    d = np.diff(off)
    return bool(d.size and np.all(d == d[0]))


def _check_options(scheme: str, boundary: str, crease_rule: str) -> None:
    if scheme not in SCHEMES:
        raise EnvshadeError(f"scheme must be one of {', '.join(SCHEMES)}, got {scheme!r}")
    if boundary not in BOUNDARIES:
        raise EnvshadeError(f"boundary must be one of {', '.join(BOUNDARIES)}, got {boundary!r}")
    if crease_rule not in CREASE_RULES:
        raise EnvshadeError(
            f"crease rule must be one of {', '.join(CREASE_RULES)}, got {crease_rule!r}"
        )


def control_level(
    mesh: Mesh,
    scheme: str = "catmull-clark",
    creases: Mapping[tuple[int, int], float] | None = None,
    corners: Mapping[int, float] | None = None,
    boundary: str = "edge-and-corner",
    edge_sharpness: ArrayLike | None = None,
    name: str = "mesh",
) -> Level:
    """Level 0: checked topology plus tags. ``edge_sharpness`` (E,) adds to ``creases``."""
    _check_options(scheme, boundary, "uniform")
    topo = build_topology(mesh, name=name, check=True)
    if scheme == "loop":
        require_triangles(topo, name)
    es = edge_sharpness_from_pairs(topo, creases, name)
    if edge_sharpness is not None:
        extra = np.asarray(edge_sharpness, dtype=np.float64)
        if extra.shape != es.shape:
            raise EnvshadeError(f"{name}: edge sharpness must be ({topo.n_edges},)")
        es = np.maximum(es, np.clip(extra, 0.0, INFINITE))
    vs = vertex_sharpness_from_map(mesh.n_vertices, corners, name)
    return Level(topo, apply_boundary_rules(topo, Sharpness(es, vs), boundary))


def refine(
    level: Level, scheme: str, boundary: str, crease_rule: str
) -> tuple[sp.csr_matrix, Level]:
    """One step: (stencil (n_child, n_parent), child Level)."""
    step = refine_catmark if scheme == "catmull-clark" else refine_loop
    r: Refinement = step(level.topo, level.sharp, crease_rule)
    S, idx, off, n_child, pairs, vals, cvs, edge_order = r
    manifold = np.ones(n_child, dtype=bool)
    manifold[: level.n_vertices] = level.topo.vertex_manifold
    return S, Level(
        faces=(idx, off, n_child), pending=(pairs, vals, cvs, manifold, boundary, edge_order)
    )


#: Peak bytes per face of the finest level (measured 600 B for Catmull-Clark on 1600 quads at
#: 3-5 levels, stencils and the refined mesh; limit stencils 2.45 KiB more), rounded up.
BYTES_PER_FACE = 700
LIMIT_BYTES_PER_FACE = 2000
#: Most refinement levels asked for at once (each multiplies the faces by 4).
MAX_LEVELS = 20


def refined_faces(mesh: Mesh, scheme: str, levels: int) -> int:
    """Faces after ``levels`` uniform steps: Catmull-Clark splits an n-gon into n quads, then
    each quad into 4; Loop each triangle into 4."""
    if levels == 0:
        return mesh.n_faces
    first = int(mesh.face_sizes.sum()) if scheme == "catmull-clark" else 4 * mesh.n_faces
    return first * 4 ** (levels - 1)


def check_subdivision(mesh: Mesh, scheme: str, levels: object, limit: bool = False) -> int:
    """``levels`` as a whole number in 0..MAX_LEVELS whose refinement (and, with ``limit``,
    limit stencils) fits the memory budget; refused before any work, naming a level that fits.
    """
    as_instance("mesh", mesh, Mesh, "build one with envshade.Mesh(vertices, faces)")
    as_choice("scheme", scheme, SCHEMES)
    n = as_int("levels", levels, lo=0, hi=MAX_LEVELS)
    per = BYTES_PER_FACE + (LIMIT_BYTES_PER_FACE if limit else 0)

    def est(k: int) -> float:
        return float(refined_faces(mesh, scheme, k)) * per

    faces = refined_faces(mesh, scheme, n)
    check_memory(
        est(n), f"{n} {scheme} levels ({faces} faces)", option="levels", estimate_of=est, lo=0
    )
    return n


def build_stencils(
    mesh: Mesh,
    scheme: str = "catmull-clark",
    levels: int = 1,
    creases: Mapping[tuple[int, int], float] | None = None,
    corners: Mapping[int, float] | None = None,
    boundary: str = "edge-and-corner",
    crease_rule: str = "uniform",
    edge_sharpness: ArrayLike | None = None,
    name: str = "mesh",
) -> StencilTable:
    """Topology and tags -> :class:`StencilTable` for ``levels`` uniform refinement steps."""
    _check_options(scheme, boundary, crease_rule)
    levels = check_subdivision(mesh, scheme, levels)
    lv = control_level(mesh, scheme, creases, corners, boundary, edge_sharpness, name)
    return extend(StencilTable(scheme, [], [lv], crease_rule, boundary), levels)


def extend(table: StencilTable, more: int) -> StencilTable:
    """A table with ``more`` further steps (shares the existing levels)."""
    mats = list(table.matrices)
    lvls = list(table.levels)
    for _ in range(more):
        S, child = refine(lvls[-1], table.scheme, table.boundary, table.crease_rule)
        mats.append(S)
        lvls.append(child)
    return StencilTable(table.scheme, mats, lvls, table.crease_rule, table.boundary)


def levels_to_resolve(level: Level, scheme: str) -> int:
    """Refinement steps after which no semi-sharp feature is left (and CC faces are quads)."""
    k = math.ceil(level.max_semisharp)
    if scheme == "catmull-clark" and np.any(level.topo.face_sizes != 4):
        k = max(k, 1)
    return k
