"""Mesh files: Wavefront OBJ (own reader/writer) and PLY (through plyfile). Polygons are kept.

Reading (with one-line errors naming the file, and the line for OBJ):
OBJ (:mod:`.objparse`): ``v``, ``vt``, ``vn`` and ``f`` records with any polygon size, all
four corner forms, 1-based or negative (relative) indices; per-corner uv/normal indices are
reduced to per-vertex values (first corner wins); unknown records are errors.
PLY (:mod:`.plyparse`): ascii or binary, vertex x/y/z (+ nx/ny/nz, s/t or u/v), face
``vertex_indices`` (or ``vertex_index``) lists; other properties and elements are skipped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import EnvshadeError
from ..geom import Mesh
from ..limits import check_memory
from .atomic import atomic_path
from .objparse import parse_obj
from .plyparse import parse_ply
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


def read_obj(path: str | os.PathLike[str]) -> Mesh:
    """Read a Wavefront OBJ file into a polygon Mesh (quads stay quads).

    All four corner forms (``v``, ``v/vt``, ``v//vn``, ``v/vt/vn``), negative (relative)
    indices; see :mod:`envshade.io.objparse` for what is read, skipped and refused.
    """
    p = Path(path)
    v, idx, sizes, nrm, uvs = parse_obj(read_text(p, errors="replace"), p)
    return Mesh(v, _split_faces(idx, sizes), normals=nrm, uvs=uvs)


def _split_faces(idx: np.ndarray, sizes: np.ndarray) -> np.ndarray | list[np.ndarray]:
    """Flat corner indices and face sizes -> an (m, k) array or a list of index arrays."""
    if sizes.min() == sizes.max():
        return idx.reshape(len(sizes), -1)
    return np.split(idx, np.cumsum(sizes)[:-1])


@dataclass
class ObjTags:
    """Subdivision tags of an OBJ file in OpenSubdiv's shape notation (0-based vertices).

    creases  : {(v0, v1): sharpness} from ``t crease 2/1/0 v0 v1 s`` (a longer int list is a
               chain of edges; one float for all of them or one per edge)
    corners  : {v: sharpness} from ``t corner 1/1/0 v s`` (several vertices likewise)
    boundary : from ``t interpolateboundary 1/0/0 k`` (OpenSubdiv's 1 edge-and-corner,
               2 edge-only; ``0/0/0`` without a value is RenderMan's "on", edge-and-corner),
               else None
    """

    creases: dict[tuple[int, int], float] = field(default_factory=dict)
    corners: dict[int, float] = field(default_factory=dict)
    boundary: str | None = None


#: OpenSubdiv shape tags envshade reads; the others of that notation (hole, creasemethod,
#: facevarying..., smoothtriangles) and any other name are refused.
TAG_NAMES = ("crease", "corner", "interpolateboundary")
_BOUNDARY = {1: "edge-and-corner", 2: "edge-only"}


def _tag_record(parts: list[str], where: str) -> tuple[list[int], list[float], int]:
    """``t NAME ni/nf/ns ...`` -> (ints, floats, number of strings), counts checked."""
    try:
        counts = [int(c) for c in parts[2].split("/")]
    except ValueError:
        raise EnvshadeError(f"{where}: malformed tag counts {parts[2][:40]!r}") from None
    if not 1 <= len(counts) <= 3 or min(counts) < 0:
        raise EnvshadeError(f"{where}: malformed tag counts {parts[2][:40]!r}")
    ni, nf, ns = (counts + [0, 0])[:3]
    vals = parts[3:]
    if len(vals) != ni + nf + ns:
        raise EnvshadeError(
            f"{where}: tag {parts[1]!r} declares {ni} ints, {nf} floats and {ns} strings "
            f"but has {len(vals)} values"
        )
    try:
        ints = [int(x) for x in vals[:ni]]
        floats = [float(x) for x in vals[ni : ni + nf]]
    except ValueError:
        raise EnvshadeError(f"{where}: malformed tag {' '.join(parts)[:80]!r}") from None
    if not all(np.isfinite(floats)) or any(x < 0 for x in floats):
        raise EnvshadeError(f"{where}: tag {parts[1]!r}: sharpness must be finite and >= 0")
    return ints, floats, ns


def _apply_tag(tags: ObjTags, name: str, ints: list[int], floats: list[float], where: str) -> None:
    ni, nf = len(ints), len(floats)
    if name == "crease":
        if ni < 2 or nf not in (1, ni - 1):
            raise EnvshadeError(f"{where}: crease needs a vertex chain and sharpness")
        for k in range(ni - 1):
            tags.creases[(ints[k], ints[k + 1])] = floats[k if nf > 1 else 0]
    elif name == "corner":
        if ni < 1 or nf not in (1, ni):
            raise EnvshadeError(f"{where}: corner needs vertices and sharpness")
        for k in range(ni):
            tags.corners[ints[k]] = floats[k if nf > 1 else 0]
    else:  # interpolateboundary; no int: RenderMan's "on" (edge-and-corner)
        if ni == 0 and nf == 0:
            tags.boundary = _BOUNDARY[1]
        elif ni != 1 or nf or ints[0] not in _BOUNDARY:
            got = ints[0] if ni == 1 and not nf else "other values"
            raise EnvshadeError(
                f"{where}: interpolateboundary takes one int, 1 (edge-and-corner) or "
                f"2 (edge-only), got {got}" + (" (0, none, is not supported)" if got == 0 else "")
            )
        else:
            tags.boundary = _BOUNDARY[ints[0]]


def read_obj_tags(path: str | os.PathLike[str]) -> ObjTags:
    """Read the ``t`` (tag) records of an OBJ file (OpenSubdiv's shape notation).

    ``crease``, ``corner`` and ``interpolateboundary`` are read; any other tag name, a count
    that does not match the values, or a vertex outside the file's vertices is an error.
    """
    p = Path(path)
    text = read_text(p, errors="replace")
    tags = ObjTags()
    n_vertices = 0
    for lineno, ln in enumerate(text.splitlines(), 1):
        parts = ln.split("#", 1)[0].split()
        if not parts:
            continue
        if parts[0] == "v":
            n_vertices += 1
        if parts[0] != "t":
            continue
        where = f"{p}:{lineno}"
        if len(parts) < 3:
            raise EnvshadeError(f"{where}: malformed tag {ln.strip()[:80]!r} (t NAME ni/nf/ns ...)")
        name = parts[1]
        if name not in TAG_NAMES:
            raise EnvshadeError(
                f"{where}: unsupported tag {name[:40]!r} (envshade reads {', '.join(TAG_NAMES)})"
            )
        ints, floats, ns = _tag_record(parts, where)
        if ns:
            raise EnvshadeError(f"{where}: tag {name!r} takes no string values")
        _apply_tag(tags, name, ints, floats, where)
    for a, b in tags.creases:
        if not (0 <= a < n_vertices and 0 <= b < n_vertices):
            raise EnvshadeError(
                f"{p}: crease ({a}, {b}) refers to a vertex outside 0..{n_vertices - 1}"
            )
    for v in tags.corners:
        if not 0 <= v < n_vertices:
            raise EnvshadeError(f"{p}: corner {v} refers to a vertex outside 0..{n_vertices - 1}")
    return tags


def _check_mesh(mesh: object) -> None:
    if not isinstance(mesh, Mesh):
        raise TypeError(f"mesh must be an envshade.geom.Mesh, not {type(mesh).__name__}")


def write_obj(path: str | os.PathLike[str], mesh: Mesh) -> Path:
    """Write a Mesh as OBJ (v, optional vt/vn per vertex, polygon f records)."""
    _check_mesh(mesh)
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
    """Read a PLY file (ascii or binary) into a polygon Mesh.

    See :mod:`envshade.io.plyparse` for the property names read and what is refused.
    """
    p = require_file(path)
    try:
        check_memory(16 * p.stat().st_size, f"reading {p}")
    except FileNotFoundError:
        raise EnvshadeError(f"{p}: no such file") from None
    except OSError as exc:
        raise EnvshadeError(f"{p}: cannot read ({exc})") from exc
    v, idx, sizes, nrm, uvs = parse_ply(p)
    return Mesh(v, _split_faces(idx, sizes), normals=nrm, uvs=uvs)


def write_ply(path: str | os.PathLike[str], mesh: Mesh, binary: bool = True) -> Path:
    """Write a Mesh as PLY (binary little-endian by default), polygons kept as lists."""
    from plyfile import PlyData, PlyElement

    _check_mesh(mesh)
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
