"""Parsing PLY (ascii, binary little- and big-endian) into a polygon mesh, through plyfile.

What is read, whatever else the file holds (colours, other elements such as Blender's
``edge``, comments): the ``vertex`` element's ``x y z`` (required), ``nx ny nz`` (normals),
``s t``, ``u v`` or ``texture_u texture_v`` (uvs), and the ``face`` element's list property
``vertex_indices`` (trimesh, Blender, the PLY spec) or ``vertex_index`` (older writers).

Refused, with one line naming the file: a file with no faces (a point cloud is not a mesh),
a vertex element without x, y or z, a face element without one of those list properties,
non-integer, negative or out-of-range indices, faces of fewer than 3 corners, NaN/Inf
coordinates (count and first vertex), and element counts the file is too short to hold.
"""

from __future__ import annotations

import io
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError

__all__ = ["parse_ply", "FACE_LISTS", "UV_NAMES"]

FACE_LISTS = ("vertex_indices", "vertex_index")
UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"))


def _header(data: bytes, p: Path) -> Any:
    from plyfile import PlyData

    bio = io.BytesIO(data)
    try:
        ply = PlyData._parse_header(bio)  # the counts, checked before anything is allocated
    except Exception as exc:  # plyfile raises PlyHeaderParseError, ValueError, KeyError ...
        raise EnvshadeError(f"{p}: not a PLY file or a malformed header ({_short(exc)})") from None
    body = len(data) - bio.tell()
    need = 0
    for el in ply.elements:
        need += el.count * sum(_min_bytes(pr, ply.text) for pr in el.properties)
        if need > body + 1:  # + 1: the last ascii value needs no separator
            raise EnvshadeError(
                f"{p}: the header declares {el.count} '{el.name}' elements, "
                f"more than the file's {body} bytes of data can hold"
            )
    return ply


def _min_bytes(prop: Any, text: bool) -> int:
    """The fewest bytes a value of ``prop`` takes: ascii a digit and a separator, binary its
    size (a list: its length field)."""
    if text:
        return 2
    return np.dtype(getattr(prop, "len_dtype", None) or prop.val_dtype).itemsize


def _short(exc: BaseException) -> str:
    return " ".join(str(exc).split())[:160] or type(exc).__name__


def _columns(vert: Any, names: tuple[str, ...], p: Path) -> NDArray[np.float64]:
    try:
        return np.stack([np.asarray(vert[n], dtype=np.float64) for n in names], axis=1)
    except (ValueError, TypeError):
        raise EnvshadeError(
            f"{p}: vertex properties {', '.join(names)} must be numbers, not lists"
        ) from None


def _finite(a: NDArray[np.float64], what: str, p: Path) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        n = int(np.count_nonzero(bad))
        first = int(np.argmax(bad.any(axis=1)))
        raise EnvshadeError(
            f"{p}: {n} non-finite value{'s' if n > 1 else ''} in vertex {what} "
            f"(first at vertex {first})"
        )


def _faces(face: Any, n: int, p: Path) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The face lists -> (flat indices, sizes), checked."""
    props = {pr.name: pr for pr in face.properties}
    name = next((f for f in FACE_LISTS if f in props and hasattr(props[f], "len_dtype")), None)
    if name is None:
        raise EnvshadeError(
            f"{p}: the face element has no list property {' or '.join(FACE_LISTS)} "
            f"(it has {', '.join(props) or 'none'})"
        )
    if np.dtype(props[name].val_dtype).kind not in "iu":
        raise EnvshadeError(f"{p}: face {name} must hold integers, not {props[name].val_dtype}")
    lists = face.data[name]
    sizes = np.fromiter(map(len, lists), np.int64, len(lists))
    if sizes.size and sizes.min() < 3:
        k = int(np.argmax(sizes < 3))
        raise EnvshadeError(f"{p}: face {k} has {sizes[k]} corners (needs >= 3)")
    if sizes.min() == sizes.max():
        flat = np.asarray(np.stack(list(lists)), np.int64).reshape(-1)
    else:
        flat = np.concatenate(list(lists)).astype(np.int64)
    bad = (flat < 0) | (flat >= n)
    if bad.any():
        c = int(np.argmax(bad))
        k = int(np.searchsorted(np.cumsum(sizes), c, side="right"))
        raise EnvshadeError(
            f"{p}: face {k} refers to vertex {int(flat[c])}, but the file has {n} (0..{n - 1})"
        )
    return flat, sizes


def parse_ply(
    data: bytes, p: Path
) -> tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64] | None,
    NDArray[np.float64] | None,
]:
    """PLY bytes -> (vertices (n, 3), face_indices (k,), face_sizes (m,), normals, uvs)."""
    from plyfile import PlyData

    hdr = _header(data, p)
    els = {el.name: el for el in hdr.elements}
    if "vertex" not in els:
        raise EnvshadeError(f"{p}: no 'vertex' element")
    if "face" not in els or els["face"].count == 0:
        raise EnvshadeError(
            f"{p}: no faces (a point cloud?); envshade reads polygon meshes "
            f"({els['vertex'].count} vertices)"
        )
    vnames = [pr.name for pr in els["vertex"].properties]
    missing = [c for c in "xyz" if c not in vnames]
    if missing:
        raise EnvshadeError(
            f"{p}: the vertex element has no {', '.join(missing)} "
            f"(it has {', '.join(vnames) or 'no properties'})"
        )
    try:
        with warnings.catch_warnings():  # numpy's "loadtxt: input contained no data" (empty lists)
            warnings.simplefilter("ignore")
            ply = PlyData.read(io.BytesIO(data), mmap=False)
    except Exception as exc:  # PlyElementParseError, ValueError, ... for a malformed body
        raise EnvshadeError(f"{p}: malformed PLY data ({_short(exc)})") from None
    vert = ply["vertex"].data
    v = _columns(vert, ("x", "y", "z"), p)
    _finite(v, "coordinates", p)
    nrm = None
    if {"nx", "ny", "nz"} <= set(vnames):
        nrm = _columns(vert, ("nx", "ny", "nz"), p)
        _finite(nrm, "normals", p)
    uvs = None
    for a, b in UV_NAMES:
        if {a, b} <= set(vnames):
            uvs = _columns(vert, (a, b), p)
            _finite(uvs, "uvs", p)
            break
    idx, sizes = _faces(ply["face"], len(v), p)
    return v, idx, sizes, nrm, uvs
