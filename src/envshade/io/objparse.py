"""Parsing Wavefront OBJ text into a polygon mesh, with errors that name the file and line.

Records (Wavefront's "Object Files (.obj)" spec, Appendix B of the Advanced Visualizer manual):

* ``v x y z [w]`` (and the common ``v x y z r g b [a]`` colour extension; colours are skipped),
  ``vt u [v [w]]``, ``vn x y z``;
* ``f`` with corners in any of the four index forms ``v``, ``v/vt``, ``v//vn``, ``v/vt/vn``;
  indices are 1-based, negative ones count back from the last record of their kind *defined
  before the face* (relative indices); 0 and out-of-range indices are errors;
* grouping, smoothing, material and display records (``o g s mg usemtl mtllib ...``), line and
  point elements (``l p``) and subdivision tags (``t``, read by ``read_obj_tags``) are skipped;
* free-form geometry (``vp curv surf cstype ...``) and any record not in the spec are errors.

NaN or Inf in any number is refused with the count and the first line. Per-corner uv/normal
indices are reduced to per-vertex values (the first corner of a vertex wins); they are kept only
when every vertex used by a face has one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError

__all__ = ["parse_obj"]

SKIPPED = frozenset(
    "o g s mg usemtl mtllib usemap maplib lod bevel c_interp d_interp shadow_obj trace_obj "
    "ctech stech l p t".split()
)
FREEFORM = frozenset(
    "vp cstype deg bmat step curv curv2 surf parm trim hole scrv sp end con".split()
)
#: record -> (allowed numbers of values, columns kept)
_NUMERIC = {"v": ((3, 4, 6, 7), 3), "vt": ((1, 2, 3), 2), "vn": ((3,), 3)}
_KIND = {"v": "vertex (v)", "vt": "texture coordinate (vt)", "vn": "normal (vn)"}


@dataclass
class _Records:
    rows: dict[str, list[list[str]]] = field(default_factory=lambda: {k: [] for k in _NUMERIC})
    lines: dict[str, list[int]] = field(default_factory=lambda: {k: [] for k in _NUMERIC})
    corners: list[str] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)
    face_lines: list[int] = field(default_factory=list)
    #: per face: how many v, vt, vn records precede it (for relative indices)
    before: list[tuple[int, int, int]] = field(default_factory=list)


def _records(text: str, p: Path) -> _Records:
    r = _Records()
    rows, lines = r.rows, r.lines
    for lineno, raw in enumerate(text.splitlines(), 1):
        toks = raw.split("#", 1)[0].split()
        if not toks:
            continue
        tag = toks[0]
        if tag in rows:
            rows[tag].append(toks[1:])
            lines[tag].append(lineno)
        elif tag == "f" or tag == "fo":
            r.corners.extend(toks[1:])
            r.sizes.append(len(toks) - 1)
            r.face_lines.append(lineno)
            r.before.append((len(rows["v"]), len(rows["vt"]), len(rows["vn"])))
        elif tag in FREEFORM:
            raise EnvshadeError(
                f"{p}:{lineno}: free-form geometry ('{tag}') is not supported; "
                "convert the curves and surfaces to polygons"
            )
        elif tag not in SKIPPED:
            raise EnvshadeError(f"{p}:{lineno}: unknown OBJ record {tag[:40]!r}")
    return r


def _numbers(r: _Records, tag: str, p: Path) -> NDArray[np.float64]:
    """The ``tag`` records as an (n, cols) float array, checked: counts, numbers, finite."""
    counts, cols = _NUMERIC[tag]
    rows, lines = r.rows[tag], r.lines[tag]
    if not rows:
        return np.zeros((0, cols))
    lens = np.fromiter(map(len, rows), np.int64, len(rows))
    bad = ~np.isin(lens, counts)
    if bad.any():
        k = int(np.argmax(bad))
        want = ", ".join(map(str, counts[:-1])) + f" or {counts[-1]}" if len(counts) > 1 else "3"
        raise EnvshadeError(f"{p}:{lines[k]}: '{tag}' needs {want} numbers, got {lens[k]}")
    width = max(int(lens.max()), cols)
    if int(lens.min()) != width:
        rows = [row + ["0"] * (width - len(row)) for row in rows]
    try:
        a = np.array(rows, dtype=np.float64)
    except ValueError:
        for row, ln in zip(rows, lines, strict=True):
            for x in row:
                try:
                    float(x)
                except ValueError:
                    raise EnvshadeError(f"{p}:{ln}: '{tag}': {x[:40]!r} is not a number") from None
        raise  # pragma: no cover - numpy and float() agree on what is a number
    bad2 = ~np.isfinite(a)
    if bad2.any():
        n = int(np.count_nonzero(bad2))
        k = int(np.argmax(bad2.any(axis=1)))
        raise EnvshadeError(
            f"{p}:{lines[k]}: {n} non-finite value{'s' if n > 1 else ''} in '{tag}' records "
            f"(first in {tag} {k + 1}, line {lines[k]})"
        )
    return np.ascontiguousarray(a[:, :cols])


def _corner_ints(strs: list[str], r: _Records, face_of: NDArray[np.int64], p: Path) -> NDArray:
    """Corner index strings ('' = absent -> 0) as int64, with the line of a malformed one."""
    try:
        return np.array([s or "0" for s in strs]).astype(np.int64)
    except (ValueError, OverflowError):
        for k, s in enumerate(strs):
            try:
                ok = not s or abs(int(s)) < 2**62
            except ValueError:
                ok = False
            if not ok:
                ln = r.face_lines[int(face_of[k])]
                raise EnvshadeError(
                    f"{p}:{ln}: bad face corner {r.corners[k][:40]!r} (an index is not an integer)"
                ) from None
        raise  # pragma: no cover


def _resolve(
    raw: NDArray[np.int64],
    sel: NDArray[np.int64],
    col: int,
    total: int,
    r: _Records,
    face_of: NDArray[np.int64],
    p: Path,
) -> NDArray[np.int64]:
    """Indices ``raw[sel]`` of kind ``col`` (0 v, 1 vt, 2 vn), 1-based or negative-relative,
    -> 0-based, every one in range (else an error naming the line, the corner and the index)."""
    raw = raw[sel]
    before = np.array([b[col] for b in r.before], np.int64)[face_of[sel]]
    idx = np.where(raw > 0, raw - 1, before + raw)
    bad = (raw == 0) | (idx < 0) | (idx >= total)
    if bad.any():
        k = int(np.argmax(bad))
        c = int(sel[k])
        ln, v = r.face_lines[int(face_of[c])], int(raw[k])
        kind = _KIND[("v", "vt", "vn")[col]]
        if v == 0:
            why = f"index 0 (OBJ indices start at 1; {kind})"
        elif v < 0:
            why = f"{kind} {v}, but only {int(before[k])} precede the face"
        else:
            why = f"{kind} {v}, but the file has {total}"
        raise EnvshadeError(f"{p}:{ln}: face corner {r.corners[c][:40]!r} refers to {why}")
    return idx


def _per_vertex(
    vidx: NDArray[np.int64], other: NDArray[np.int64], has: NDArray[np.bool_], n: int
) -> NDArray[np.int64] | None:
    """Per-vertex index of a corner attribute (first corner wins), or None if one is missing."""
    if not has.any():
        return None
    of = np.full(n, -1, np.int64)
    sel = np.flatnonzero(has)
    uniq, first = np.unique(vidx[sel], return_index=True)
    of[uniq] = other[sel][first]
    used = np.unique(vidx)
    if np.any(of[used] < 0):
        return None
    return np.maximum(of, 0)


def parse_obj(
    text: str, p: Path
) -> tuple[
    NDArray[np.float64],
    NDArray[np.int64],
    NDArray[np.int64],
    NDArray[np.float64] | None,
    NDArray[np.float64] | None,
]:
    """OBJ text -> (vertices (n, 3), face_indices (k,), face_sizes (m,), normals, uvs).

    ``p`` only names the file in errors. Normals and uvs are (n, 3) / (n, 2) or None.
    """
    r = _records(text, p)
    v, vt, vn = (_numbers(r, t, p) for t in ("v", "vt", "vn"))
    if len(v) == 0:
        raise EnvshadeError(f"{p}: no vertices ('v' records)")
    if not r.sizes:
        raise EnvshadeError(f"{p}: no faces ('f' records); envshade reads polygon meshes")
    sizes = np.array(r.sizes, np.int64)
    if sizes.min() < 3:
        k = int(np.argmax(sizes < 3))
        raise EnvshadeError(f"{p}:{r.face_lines[k]}: a face needs 3 corners, got {sizes[k]}")
    face_of = np.repeat(np.arange(len(sizes)), sizes)
    split = [c.split("/") for c in r.corners]
    nparts = np.fromiter(map(len, split), np.int64, len(split))
    empty_v = np.fromiter((not s[0] for s in split), bool, len(split))
    bad = (nparts > 3) | empty_v
    if bad.any():
        k = int(np.argmax(bad))
        raise EnvshadeError(
            f"{p}:{r.face_lines[int(face_of[k])]}: bad face corner {r.corners[k][:40]!r} "
            "(use v, v/vt, v//vn or v/vt/vn)"
        )
    cols = [[s[j] if len(s) > j else "" for s in split] for j in range(3)]
    raw = [_corner_ints(c, r, face_of, p) for c in cols]
    vidx = _resolve(raw[0], np.arange(len(split)), 0, len(v), r, face_of, p)
    has_t, has_n = raw[1] != 0, raw[2] != 0
    tidx = np.zeros_like(vidx)
    nidx = np.zeros_like(vidx)
    if has_t.any():
        tidx[has_t] = _resolve(raw[1], np.flatnonzero(has_t), 1, len(vt), r, face_of, p)
    if has_n.any():
        nidx[has_n] = _resolve(raw[2], np.flatnonzero(has_n), 2, len(vn), r, face_of, p)
    t_of = _per_vertex(vidx, tidx, has_t, len(v))
    n_of = _per_vertex(vidx, nidx, has_n, len(v))
    uvs = None if t_of is None else vt[t_of]
    nrm = None if n_of is None else vn[n_of]
    return v, vidx, sizes, nrm, uvs
