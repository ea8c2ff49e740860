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

import itertools
import re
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


_COMMENT = re.compile(r"#[^\n\r]*")
#: the index of a corner part that is absent ('' in 1//2 or 1/2): distinct from a literal 0
ABSENT = -(2**62)


@dataclass
class _Records:
    rows: dict[str, list[list[str]]] = field(default_factory=dict)
    lines: dict[str, list[int]] = field(default_factory=dict)
    corners: list[str] = field(default_factory=list)
    sizes: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    face_lines: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, np.int64))
    #: (m, 3): how many v, vt, vn records precede each face (for relative indices)
    before: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 3), np.int64))


def _records(text: str, p: Path) -> _Records:
    """The records grouped by tag, with their line numbers (one pass of str methods per line,
    the grouping done by list comprehensions and NumPy)."""
    if "#" in text:
        text = _COMMENT.sub("", text)
    heads = [ln.split() for ln in text.splitlines()]
    tags = {h[0] for h in heads if h}
    unknown = tags - SKIPPED - {"f", "fo", *_NUMERIC}
    if unknown:
        lineno, tag = next((i + 1, h[0]) for i, h in enumerate(heads) if h and h[0] in unknown)
        if tag in FREEFORM:
            raise EnvshadeError(
                f"{p}:{lineno}: free-form geometry ('{tag}') is not supported; "
                "convert the curves and surfaces to polygons"
            )
        raise EnvshadeError(f"{p}:{lineno}: unknown OBJ record {tag[:40]!r}")
    r = _Records()
    where = {}
    for tag in _NUMERIC:
        idx = [i for i, h in enumerate(heads) if h and h[0] == tag] if tag in tags else []
        where[tag] = np.array(idx, np.int64)
        r.lines[tag] = [i + 1 for i in idx]
        r.rows[tag] = [heads[i] for i in idx]  # the tag, then the numbers
    fidx = [i for i, h in enumerate(heads) if h and (h[0] == "f" or h[0] == "fo")]
    r.sizes = np.fromiter((len(heads[i]) - 1 for i in fidx), np.int64, len(fidx))
    r.corners = list(itertools.chain.from_iterable(heads[i][1:] for i in fidx))
    face_at = np.array(fidx, np.int64)
    r.face_lines = face_at + 1
    r.before = np.stack([np.searchsorted(where[t], face_at) for t in _NUMERIC], axis=1)
    return r


def _numbers(r: _Records, tag: str, p: Path) -> NDArray[np.float64]:
    """The ``tag`` records as an (n, cols) float array, checked: counts, numbers, finite."""
    counts, cols = _NUMERIC[tag]
    rows, lines = r.rows[tag], r.lines[tag]
    if not rows:
        return np.zeros((0, cols))
    lens = np.fromiter(map(len, rows), np.int64, len(rows)) - 1  # rows start with the tag
    bad = ~np.isin(lens, counts)
    if bad.any():
        k = int(np.argmax(bad))
        want = ", ".join(map(str, counts[:-1])) + f" or {counts[-1]}" if len(counts) > 1 else "3"
        raise EnvshadeError(f"{p}:{lines[k]}: '{tag}' needs {want} numbers, got {lens[k]}")
    width = max(int(lens.max()), cols)
    if int(lens.min()) != width:
        rows = [row + ["0"] * (width - len(row) + 1) for row in rows]
    try:
        flat = itertools.chain.from_iterable(row[1:] for row in rows)
        a = np.fromiter(map(float, flat), np.float64, len(rows) * width).reshape(-1, width)
    except ValueError:
        for row, ln in zip(rows, lines, strict=True):
            for x in row[1:]:
                try:
                    float(x)
                except ValueError:
                    raise EnvshadeError(f"{p}:{ln}: '{tag}': {x[:40]!r} is not a number") from None
        raise  # pragma: no cover - the loop finds what float() refused
    bad2 = ~np.isfinite(a)
    if bad2.any():
        n = int(np.count_nonzero(bad2))
        k = int(np.argmax(bad2.any(axis=1)))
        raise EnvshadeError(
            f"{p}:{lines[k]}: {n} non-finite value{'s' if n > 1 else ''} in '{tag}' records "
            f"(first in {tag} {k + 1}, line {lines[k]})"
        )
    return np.ascontiguousarray(a[:, :cols])


def _corner_table(r: _Records, face_of: NDArray[np.int64], p: Path) -> NDArray[np.int64]:
    """(k, 3) v, vt, vn index of every corner (ABSENT where a part is missing).

    Fast path: every corner has the same form, so the joined text splits into k * parts ints.
    Otherwise (mixed forms, malformed corners) corner by corner, naming the line of a bad one.
    """
    k = len(r.corners)
    joined = " ".join(r.corners).replace("//", f"/{ABSENT}/")
    slashes = joined.count("/")
    if slashes % k == 0 and slashes // k <= 2:
        parts = slashes // k + 1
        nums = joined.replace("/", " ").split()
        fixed = joined.split(" ")
        per = np.fromiter(map(str.count, fixed, itertools.repeat("/")), np.int64, len(fixed))
        if len(nums) == k * parts and len(fixed) == k and np.all(per == parts - 1):
            try:
                a = np.array(list(map(int, nums)), np.int64).reshape(k, parts)
            except (ValueError, OverflowError):
                pass
            else:
                out = np.full((k, 3), ABSENT, np.int64)
                out[:, :parts] = a
                return out
    split = [c.split("/") for c in r.corners]
    out = np.full((k, 3), ABSENT, np.int64)
    for c, sp in enumerate(split):
        try:
            if len(sp) > 3 or not sp[0]:
                raise ValueError
            for j, x in enumerate(sp):
                if x:
                    out[c, j] = int(x)
        except (ValueError, OverflowError):
            raise EnvshadeError(
                f"{p}:{r.face_lines[int(face_of[c])]}: bad face corner {r.corners[c][:40]!r} "
                "(use v, v/vt, v//vn or v/vt/vn with integer indices)"
            ) from None
    return out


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
    before = r.before[face_of[sel], col]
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
    if not r.sizes.size:
        raise EnvshadeError(f"{p}: no faces ('f' records); envshade reads polygon meshes")
    sizes = r.sizes
    if sizes.min() < 3:
        k = int(np.argmax(sizes < 3))
        raise EnvshadeError(f"{p}:{r.face_lines[k]}: a face needs 3 corners, got {sizes[k]}")
    face_of = np.repeat(np.arange(len(sizes)), sizes)
    raw = _corner_table(r, face_of, p)
    every = np.arange(len(raw))
    vidx = _resolve(raw[:, 0], every, 0, len(v), r, face_of, p)
    has_t, has_n = raw[:, 1] != ABSENT, raw[:, 2] != ABSENT
    tidx = np.zeros_like(vidx)
    nidx = np.zeros_like(vidx)
    if has_t.any():
        tidx[has_t] = _resolve(raw[:, 1], np.flatnonzero(has_t), 1, len(vt), r, face_of, p)
    if has_n.any():
        nidx[has_n] = _resolve(raw[:, 2], np.flatnonzero(has_n), 2, len(vn), r, face_of, p)
    t_of = _per_vertex(vidx, tidx, has_t, len(v))
    n_of = _per_vertex(vidx, nidx, has_n, len(v))
    uvs = None if t_of is None else vt[t_of]
    nrm = None if n_of is None else vn[n_of]
    return v, vidx, sizes, nrm, uvs
