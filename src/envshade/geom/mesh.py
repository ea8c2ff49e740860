"""Polygon meshes: an immutable container and the array functions behind it.

Vertices are (n, 3) float64; faces are polygons of any size, counter-clockwise seen from the
front. Faces are stored compactly as one flat index array plus offsets (CSR), so a quad mesh
stays a quad mesh and mixed meshes cost no padding.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_array
from ..errors import EnvshadeError

__all__ = ["Mesh", "triangulate_faces", "face_normals", "vertex_normals"]

FaceInput = ArrayLike | Sequence[Sequence[int]]


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _pack_faces(faces: FaceInput) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Faces as (m, k) array or a sequence of index sequences -> (flat indices, offsets).

    Indices must be whole numbers (1.5 is refused, never truncated); TypeError for non-numbers.
    """
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        arr = as_array("mesh faces", faces, dtype=np.int64)
        m, k = arr.shape
        return arr.reshape(-1), np.arange(m + 1, dtype=np.int64) * k
    if isinstance(faces, str | bytes) or not hasattr(faces, "__iter__"):
        raise TypeError(f"mesh faces must be index sequences, not {type(faces).__name__}")
    seq: list[Any] = list(faces)  # type: ignore[arg-type]
    if not seq:
        return np.zeros(0, np.int64), np.zeros(1, np.int64)
    try:
        sizes = np.fromiter((len(f) for f in seq), dtype=np.int64, count=len(seq))
    except TypeError:
        raise TypeError("mesh faces must be a sequence of index sequences") from None
    if np.all(sizes == sizes[0]):
        return _pack_faces(as_array("mesh faces", seq, dtype=np.int64))
    flat = as_array("mesh faces", [i for f in seq for i in f], dtype=np.int64)
    return flat, np.concatenate([[0], np.cumsum(sizes)])


class Mesh:
    """An immutable polygon mesh.

    vertices : (n, 3) float64
    faces    : (m, k) int array, or a sequence of index sequences of any sizes (>= 3)
    normals  : optional (n, 3) per-vertex unit normals
    uvs      : optional (n, 2) per-vertex texture coordinates

    Every method returns new arrays or a new Mesh; the stored arrays are read-only.
    """

    __slots__ = ("_vertices", "_indices", "_offsets", "_normals", "_uvs", "__weakref__")

    def __init__(
        self,
        vertices: ArrayLike,
        faces: FaceInput,
        normals: ArrayLike | None = None,
        uvs: ArrayLike | None = None,
    ) -> None:
        v = as_array("mesh vertices", vertices, shape=(None, 3))
        idx, off = _pack_faces(faces)
        sizes = np.diff(off)
        if sizes.size and sizes.min() < 3:
            bad = int(np.argmax(sizes < 3))
            raise EnvshadeError(f"mesh face {bad} has {int(sizes[bad])} vertices (needs >= 3)")
        if idx.size and (idx.min() < 0 or idx.max() >= len(v)):
            bad = int(np.searchsorted(off, np.argmax((idx < 0) | (idx >= len(v))), "right") - 1)
            raise EnvshadeError(f"mesh face {bad} refers to a vertex outside 0..{len(v) - 1}")
        self._vertices = _readonly(v)
        self._indices = _readonly(idx)
        self._offsets = _readonly(off)
        self._normals = None if normals is None else _readonly(as_array("mesh normals", normals))
        self._uvs = None if uvs is None else _readonly(as_array("mesh uvs", uvs))
        if self._normals is not None and self._normals.shape != v.shape:
            raise EnvshadeError(f"mesh normals must be {v.shape}, got {self._normals.shape}")
        if self._uvs is not None and self._uvs.shape != (len(v), 2):
            raise EnvshadeError(f"mesh uvs must be ({len(v)}, 2), got {self._uvs.shape}")

    # -- storage ---------------------------------------------------------------------------
    @property
    def vertices(self) -> NDArray[np.float64]:
        """(n, 3) float64 positions (read-only)."""
        return self._vertices

    @property
    def face_indices(self) -> NDArray[np.int64]:
        """All face corners, flat (read-only).

        Face f is ``face_indices[face_offsets[f]:face_offsets[f + 1]]``.
        """
        return self._indices

    @property
    def face_offsets(self) -> NDArray[np.int64]:
        """(m + 1,) start of each face in :attr:`face_indices`."""
        return self._offsets

    @property
    def face_sizes(self) -> NDArray[np.int64]:
        """(m,) number of corners of each face."""
        return np.diff(self._offsets)

    @property
    def normals(self) -> NDArray[np.float64] | None:
        return self._normals

    @property
    def uvs(self) -> NDArray[np.float64] | None:
        return self._uvs

    @property
    def n_vertices(self) -> int:
        return len(self._vertices)

    @property
    def n_faces(self) -> int:
        return len(self._offsets) - 1

    @property
    def is_uniform(self) -> bool:
        """True when every face has the same number of corners."""
        s = self.face_sizes
        return bool(s.size == 0 or np.all(s == s[0]))

    @property
    def is_triangles(self) -> bool:
        s = self.face_sizes
        return bool(s.size > 0 and np.all(s == 3))

    @property
    def faces(self) -> NDArray[np.int64] | list[NDArray[np.int64]]:
        """(m, k) array when all faces have k corners, else a list of (k_f,) arrays."""
        if self.is_uniform:
            k = int(self.face_sizes[0]) if self.n_faces else 3
            return self._indices.reshape(-1, k)
        return np.split(self._indices, self._offsets[1:-1])

    def replace(self, **kw: Any) -> Mesh:
        """A copy with some of vertices / faces / normals / uvs replaced."""
        args: dict[str, Any] = {
            "vertices": self._vertices,
            "faces": self.faces,
            "normals": self._normals,
            "uvs": self._uvs,
        }
        args.update(kw)
        return Mesh(**args)

    # -- derived geometry --------------------------------------------------------------------
    def triangles(self) -> NDArray[np.int64]:
        """(t, 3) fan triangulation of every face (exact for convex polygons)."""
        return triangulate_faces(self._indices, self._offsets)

    def triangulate(self) -> Mesh:
        """The same surface with triangle faces (fan split of each polygon)."""
        return Mesh(self._vertices, self.triangles(), self._normals, self._uvs)

    def face_normals(self) -> NDArray[np.float64]:
        """(m, 3) unit normals of the faces (Newell's method, right-hand rule on the corners)."""
        return face_normals(self._vertices, self._indices, self._offsets)

    def vertex_normals(self) -> NDArray[np.float64]:
        """(n, 3) angle-weighted unit vertex normals (Thürmer & Wüthrich 1998)."""
        return vertex_normals(self._vertices, self.triangles())

    def with_normals(self) -> Mesh:
        """This mesh with :meth:`vertex_normals` attached (keeps existing normals)."""
        return self if self._normals is not None else self.replace(normals=self.vertex_normals())

    def bounds(self) -> NDArray[np.float64]:
        """(2, 3) axis-aligned box: [min corner, max corner]."""
        return np.stack([self._vertices.min(axis=0), self._vertices.max(axis=0)])

    def transformed(self, matrix: ArrayLike) -> Mesh:
        """Apply a 4x4 (or 3x3) matrix to positions; normals use the inverse transpose."""
        m = np.asarray(matrix, dtype=np.float64)
        lin = m[:3, :3]
        v = self._vertices @ lin.T + (m[:3, 3] if m.shape == (4, 4) else 0.0)
        n = None
        if self._normals is not None:
            n = self._normals @ np.linalg.inv(lin)
            n /= np.linalg.norm(n, axis=1, keepdims=True)
        return self.replace(vertices=v, normals=n)

    def __repr__(self) -> str:
        sizes = np.unique(self.face_sizes)
        return f"Mesh({self.n_vertices} vertices, {self.n_faces} faces of sizes {sizes.tolist()})"


def triangulate_faces(indices: NDArray[np.int64], offsets: NDArray[np.int64]) -> NDArray[np.int64]:
    """Fan-triangulate CSR polygons: (t, 3) with t = sum(k_f - 2)."""
    sizes = np.diff(offsets)
    if sizes.size == 0:
        return np.zeros((0, 3), np.int64)
    ntri = sizes - 2
    face = np.repeat(np.arange(len(sizes)), ntri)
    local = np.arange(int(ntri.sum())) - np.repeat(np.cumsum(ntri) - ntri, ntri)
    start = offsets[:-1][face]
    return np.stack(
        [indices[start], indices[start + local + 1], indices[start + local + 2]], axis=1
    )


def face_normals(
    vertices: NDArray[np.float64], indices: NDArray[np.int64], offsets: NDArray[np.int64]
) -> NDArray[np.float64]:
    """(m, 3) unit face normals by Newell's method (robust for non-planar polygons)."""
    sizes = np.diff(offsets)
    face = np.repeat(np.arange(len(sizes)), sizes)
    nxt = np.arange(len(indices)) + 1
    ends = offsets[1:][face]
    nxt = np.where(nxt == ends, offsets[:-1][face], nxt)
    a = vertices[indices]
    b = vertices[indices[nxt]]
    contrib = np.cross(a, b)
    n = np.zeros((len(sizes), 3))
    np.add.at(n, face, contrib)
    return _normalize(n)


def vertex_normals(
    vertices: NDArray[np.float64], triangles: NDArray[np.int64]
) -> NDArray[np.float64]:
    """Angle-weighted vertex normals, (n, 3) unit; vertices used by no triangle get (0, 0, 0)."""
    p = vertices[triangles]  # (t, 3 corners, 3)
    fn = _normalize(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    e1 = _normalize(np.roll(p, -1, axis=1) - p)
    e2 = _normalize(np.roll(p, 1, axis=1) - p)
    ang = np.arccos(np.clip(np.einsum("tcx,tcx->tc", e1, e2), -1.0, 1.0))
    acc = np.zeros_like(vertices)
    for c in range(3):  # three corners, vectorized over triangles
        np.add.at(acc, triangles[:, c], fn * ang[:, c, None])
    return _normalize(acc)


def _normalize(v: NDArray[np.float64]) -> NDArray[np.float64]:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)
