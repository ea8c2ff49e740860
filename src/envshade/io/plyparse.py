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

from ..checks import nonfinite_message
from ..errors import EnvshadeError

__all__ = ["parse_ply", "FACE_LISTS", "UV_NAMES"]

FACE_LISTS = ("vertex_indices", "vertex_index")
UV_NAMES = (("s", "t"), ("u", "v"), ("texture_u", "texture_v"))


#: The header is read from at most this many first bytes of the file.
MAX_HEADER = 1 << 20


def _header(head: bytes, size: int, p: Path) -> tuple[Any, int]:
    """The parsed header of a file of ``size`` bytes that starts with ``head``, and where it
    ends; the element counts are checked against the bytes that follow, before anything is
    allocated."""
    from plyfile import PlyData

    bio = io.BytesIO(head)
    try:
        ply = PlyData._parse_header(bio)
    except Exception as exc:  # plyfile raises PlyHeaderParseError, ValueError, KeyError ...
        raise EnvshadeError(f"{p}: not a PLY file or a malformed header ({_short(exc)})") from None
    body = size - bio.tell()
    need = 0
    for el in ply.elements:
        if el.count < 0:
            raise EnvshadeError(f"{p}: the header declares {el.count} '{el.name}' elements")
        need += el.count * sum(_min_bytes(pr, ply.text) for pr in el.properties)
        if need > body + 1:  # + 1: the last ascii value needs no separator
            raise EnvshadeError(
                f"{p}: the header declares {el.count} '{el.name}' elements, "
                f"more than the file's {body} bytes of data can hold"
            )
    return ply, bio.tell()


def _face_list_length(hdr: Any, header_end: int, p: Path) -> dict[str, dict[str, int]]:
    """``known_list_len`` for plyfile when a binary face element's first list says k corners:
    then all of it is memory-mapped in one go if every face has k (else plyfile refuses, and
    the faces are read one by one). Empty when the guess does not apply."""
    if hdr.text:
        return {}
    offset = header_end
    for el in hdr.elements:
        lists = [pr for pr in el.properties if hasattr(pr, "len_dtype")]
        if el.name == "face":
            if len(lists) != 1 or el.properties[0] is not lists[0] or el.count == 0:
                return {}
            dt = np.dtype(lists[0].len_dtype).newbyteorder(hdr.byte_order)
            with p.open("rb") as fh:
                fh.seek(offset)
                raw = fh.read(dt.itemsize)
            if len(raw) < dt.itemsize:
                return {}
            return {"face": {lists[0].name: int(np.frombuffer(raw, dt)[0])}}
        if lists:
            return {}
        offset += el.count * np.dtype(el.dtype(hdr.byte_order)).itemsize
    return {}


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
    msg = nonfinite_message(f"vertex {what}", a)  # index (vertex, component)
    if msg:
        raise EnvshadeError(f"{p}: {msg}")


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
    if isinstance(lists, np.ndarray) and lists.ndim == 2:  # read as fixed-length lists
        sizes = np.full(len(lists), lists.shape[1], np.int64)
    else:
        sizes = np.fromiter(map(len, lists), np.int64, len(lists))
    if sizes.size and sizes.min() < 3:
        k = int(np.argmax(sizes < 3))
        raise EnvshadeError(f"{p}: face {k} has {sizes[k]} corners (needs >= 3)")
    if isinstance(lists, np.ndarray) and lists.ndim == 2:
        flat = lists.astype(np.int64).reshape(-1)
    elif sizes.min() == sizes.max():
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
    p: Path,
) -> tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64] | None,
    NDArray[np.float64] | None,
]:
    """A PLY file -> (vertices (n, 3), face_indices (k,), face_sizes (m,), normals, uvs)."""
    from plyfile import PlyData

    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            head = fh.read(MAX_HEADER)
    except FileNotFoundError:
        raise EnvshadeError(f"{p}: no such file") from None
    except OSError as exc:
        raise EnvshadeError(f"{p}: cannot read ({exc})") from exc
    hdr, header_end = _header(head, size, p)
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
    ply = None
    known = _face_list_length(hdr, header_end, p)
    for attempt in ([known] if known else []) + [{}]:
        try:
            with warnings.catch_warnings():  # numpy's "loadtxt: input contained no data"
                warnings.simplefilter("ignore")
                ply = PlyData.read(str(p), mmap="c", known_list_len=attempt)
            break
        except Exception as exc:  # PlyElementParseError, ValueError, ... for a malformed body
            if not attempt:
                raise EnvshadeError(f"{p}: malformed PLY data ({_short(exc)})") from None
    assert ply is not None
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
