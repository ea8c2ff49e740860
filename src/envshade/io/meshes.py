"""Mesh files: Wavefront OBJ (own reader/writer) and PLY (through plyfile). Polygons are kept.

OBJ: ``v``, ``vt``, ``vn`` and ``f`` records with any polygon size, 1-based or negative
indices; per-corner uv/normal indices are reduced to per-vertex values (first corner wins).
Other records are ignored. PLY: ascii or binary, vertex x/y/z (+ nx/ny/nz, s/t or u/v),
face ``vertex_indices`` (or ``vertex_index``) lists.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError
from ..geom import Mesh
from .atomic import atomic_path
from .textfiles import read_text, require_file

__all__ = [
    "ObjTags",
    "read_mesh",
    "write_mesh",
    "read_obj",
    "read_obj_tags",
    "write_obj",
    "read_ply",
    "write_ply",
]


def read_mesh(path: str | os.PathLike[str]) -> Mesh:
    """Read .obj or .ply by extension."""
    p = Path(path)
    if p.is_dir():
        require_file(p)  # "is a directory"
    ext = p.suffix.lower()
    if ext == ".obj":
        return read_obj(p)
    if ext == ".ply":
        return read_ply(p)
    raise EnvshadeError(f"{p}: unsupported mesh format {ext or '(none)'}; use .obj or .ply")


def write_mesh(path: str | os.PathLike[str], mesh: Mesh) -> Path:
    """Write .obj or .ply by extension (atomically)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".obj":
        return write_obj(p, mesh)
    if ext == ".ply":
        return write_ply(p, mesh)
    raise EnvshadeError(f"{p}: unsupported mesh format {ext or '(none)'}; use .obj or .ply")


def _floats(lines: list[str], p: Path, what: str, ncol: int) -> NDArray[np.float64]:
    if not lines:
        return np.zeros((0, ncol))
    try:
        rows = [ln.split()[1 : 1 + ncol] for ln in lines]
        return np.array(rows, dtype=np.float64)
    except ValueError as exc:
        raise EnvshadeError(f"{p}: malformed '{what}' record ({exc})") from exc


def read_obj(path: str | os.PathLike[str]) -> Mesh:
    """Read a Wavefront OBJ file into a polygon Mesh (quads stay quads)."""
    p = Path(path)
    text = read_text(p)
    recs: dict[str, list[str]] = {"v": [], "vt": [], "vn": [], "f": []}
    for ln in text.splitlines():
        tag = ln.split(None, 1)[0] if ln.strip() else ""
        if tag in recs:
            recs[tag].append(ln)
    v = _floats(recs["v"], p, "v", 3)
    vt = _floats(recs["vt"], p, "vt", 2)
    vn = _floats(recs["vn"], p, "vn", 3)
    if len(v) == 0:
        raise EnvshadeError(f"{p}: no vertices ('v' records)")
    n = len(v)
    faces: list[list[int]] = []
    uv_of = np.full(n, -1, dtype=np.int64)
    nrm_of = np.full(n, -1, dtype=np.int64)
    for k, ln in enumerate(recs["f"]):
        corners = ln.split()[1:]
        if len(corners) < 3:
            raise EnvshadeError(f"{p}: face {k} has fewer than 3 corners")
        face = []
        for c in corners:
            parts = c.split("/")
            try:
                vi = int(parts[0])
                ti = int(parts[1]) if len(parts) > 1 and parts[1] else 0
                ni = int(parts[2]) if len(parts) > 2 and parts[2] else 0
            except ValueError as exc:
                raise EnvshadeError(f"{p}: face {k}: bad corner {c!r}") from exc
            vi = vi - 1 if vi > 0 else n + vi
            if not 0 <= vi < n:
                raise EnvshadeError(f"{p}: face {k} refers to vertex {parts[0]} of {n}")
            if ti and uv_of[vi] < 0:
                uv_of[vi] = ti - 1 if ti > 0 else len(vt) + ti
            if ni and nrm_of[vi] < 0:
                nrm_of[vi] = ni - 1 if ni > 0 else len(vn) + ni
            face.append(vi)
        faces.append(face)
    if not faces:
        raise EnvshadeError(f"{p}: no faces ('f' records)")
    uvs = vt[uv_of] if len(vt) and np.all(uv_of >= 0) else None
    nrm = vn[nrm_of] if len(vn) and np.all(nrm_of >= 0) else None
    return Mesh(v, faces, normals=nrm, uvs=uvs)


@dataclass
class ObjTags:
    """Subdivision tags of an OBJ file in OpenSubdiv's shape notation (0-based vertices).

    creases  : {(v0, v1): sharpness} from ``t crease 2/1/0 v0 v1 s`` (a longer int list is a
               chain of edges; one float for all of them or one per edge)
    corners  : {v: sharpness} from ``t corner 1/1/0 v s`` (several vertices likewise)
    boundary : from ``t interpolateboundary 1/0/0 k`` (1 edge-and-corner, 2 edge-only), else None
    """

    creases: dict[tuple[int, int], float] = field(default_factory=dict)
    corners: dict[int, float] = field(default_factory=dict)
    boundary: str | None = None


def read_obj_tags(path: str | os.PathLike[str]) -> ObjTags:
    """Read the ``t`` (tag) records of an OBJ file; unknown tag names are ignored."""
    p = Path(path)
    text = read_text(p)
    tags = ObjTags()
    n_vertices = 0
    for lineno, ln in enumerate(text.splitlines(), 1):
        parts = ln.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "v":
            n_vertices += 1
        if parts[0] != "t" or len(parts) < 3:
            continue
        name = parts[1]
        try:
            counts = [int(c) for c in parts[2].split("/")]
            ni, nf = counts[0], counts[1] if len(counts) > 1 else 0
            ints = [int(x) for x in parts[3 : 3 + ni]]
            floats = [float(x) for x in parts[3 + ni : 3 + ni + nf]]
        except (ValueError, IndexError) as exc:
            raise EnvshadeError(f"{p}:{lineno}: malformed tag {ln.strip()!r}") from exc
        if len(ints) != ni or len(floats) != nf:
            raise EnvshadeError(f"{p}:{lineno}: tag {name!r} declares {ni} ints and {nf} floats")
        if name == "crease":
            if ni < 2 or nf not in (1, ni - 1):
                raise EnvshadeError(f"{p}:{lineno}: crease needs a vertex chain and sharpness")
            for k in range(ni - 1):
                tags.creases[(ints[k], ints[k + 1])] = floats[k if nf > 1 else 0]
        elif name == "corner":
            if ni < 1 or nf not in (1, ni):
                raise EnvshadeError(f"{p}:{lineno}: corner needs vertices and sharpness")
            for k in range(ni):
                tags.corners[ints[k]] = floats[k if nf > 1 else 0]
        elif name == "interpolateboundary" and ni >= 1:
            tags.boundary = {1: "edge-and-corner", 2: "edge-only"}.get(ints[0])
    for a, b in tags.creases:
        if not (0 <= a < n_vertices and 0 <= b < n_vertices):
            raise EnvshadeError(
                f"{p}: crease ({a}, {b}) refers to a vertex outside 0..{n_vertices - 1}"
            )
    for v in tags.corners:
        if not 0 <= v < n_vertices:
            raise EnvshadeError(f"{p}: corner {v} refers to a vertex outside 0..{n_vertices - 1}")
    return tags


def write_obj(path: str | os.PathLike[str], mesh: Mesh) -> Path:
    """Write a Mesh as OBJ (v, optional vt/vn per vertex, polygon f records)."""
    p = Path(path)
    chunks = [
        "# envshade\n",
        "".join(f"v {x!r} {y!r} {z!r}\n" for x, y, z in mesh.vertices.tolist()),
    ]
    has_t, has_n = mesh.uvs is not None, mesh.normals is not None
    if mesh.uvs is not None:
        chunks.append("".join(f"vt {a!r} {b!r}\n" for a, b in mesh.uvs.tolist()))
    if mesh.normals is not None:
        chunks.append("".join(f"vn {a!r} {b!r} {c!r}\n" for a, b, c in mesh.normals.tolist()))
    idx = (mesh.face_indices + 1).astype(str)
    if has_t and has_n:
        corner = np.char.add(np.char.add(np.char.add(np.char.add(idx, "/"), idx), "/"), idx)
    elif has_t:
        corner = np.char.add(np.char.add(idx, "/"), idx)
    elif has_n:
        corner = np.char.add(np.char.add(idx, "//"), idx)
    else:
        corner = idx
    off = mesh.face_offsets
    parts = np.split(corner, off[1:-1])
    chunks.append("".join("f " + " ".join(f.tolist()) + "\n" for f in parts))
    with atomic_path(p) as tmp:
        tmp.write_text("".join(chunks))
    return p


def read_ply(path: str | os.PathLike[str]) -> Mesh:
    """Read a PLY file (ascii or binary) into a polygon Mesh."""
    from plyfile import PlyData

    p = require_file(path)
    try:
        ply = PlyData.read(str(p))
        vert = ply["vertex"].data
        face = ply["face"].data
    except Exception as exc:  # plyfile raises several unrelated types for malformed files
        raise EnvshadeError(f"{p}: not a readable PLY mesh ({exc})") from exc
    names = vert.dtype.names or ()
    v = np.stack([vert["x"], vert["y"], vert["z"]], axis=1).astype(np.float64)
    nrm = None
    if {"nx", "ny", "nz"} <= set(names):
        nrm = np.stack([vert["nx"], vert["ny"], vert["nz"]], axis=1).astype(np.float64)
    uvs = None
    for a, b in (("s", "t"), ("u", "v"), ("texture_u", "texture_v")):
        if {a, b} <= set(names):
            uvs = np.stack([vert[a], vert[b]], axis=1).astype(np.float64)
            break
    fname = "vertex_indices" if "vertex_indices" in (face.dtype.names or ()) else "vertex_index"
    lists = face[fname]
    return Mesh(v, [np.asarray(f, dtype=np.int64) for f in lists], normals=nrm, uvs=uvs)


def write_ply(path: str | os.PathLike[str], mesh: Mesh, binary: bool = True) -> Path:
    """Write a Mesh as PLY (binary little-endian by default), polygons kept as lists."""
    from plyfile import PlyData, PlyElement

    p = Path(path)
    fields = [("x", "f8"), ("y", "f8"), ("z", "f8")]
    cols = [mesh.vertices]
    if mesh.normals is not None:
        fields += [("nx", "f8"), ("ny", "f8"), ("nz", "f8")]
        cols.append(mesh.normals)
    if mesh.uvs is not None:
        fields += [("s", "f8"), ("t", "f8")]
        cols.append(mesh.uvs)
    allc = np.hstack(cols)
    vert = np.empty(mesh.n_vertices, dtype=fields)
    for k, (name, _) in enumerate(fields):
        vert[name] = allc[:, k]
    faces = np.empty(mesh.n_faces, dtype=[("vertex_indices", "O")])
    faces["vertex_indices"] = [
        f.astype(np.int32) for f in np.split(mesh.face_indices, mesh.face_offsets[1:-1])
    ]
    data = PlyData(
        [PlyElement.describe(vert, "vertex"), PlyElement.describe(faces, "face")], text=not binary
    )
    with atomic_path(p) as tmp:
        data.write(str(tmp))
    return p
