"""The envshade surface JSON format: NURBS curves, surfaces and trim loops (docs/surface-json.md).

Reading validates everything and raises EnvshadeError with one line that names the file and
the field, e.g. ``model.json: surfaces[0].knots_u: must be non-decreasing (...)``: a document
nested deeper than :data:`MAX_DEPTH`, an unknown field, a boolean where a number belongs, NaN/Inf
(count and first index) and coordinates beyond :data:`MAX_COORD` are refused like any other
schema error. Writing is atomic (temporary file, then rename).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import nonfinite_message
from ..errors import EnvshadeError
from ..geom.nurbs import NurbsCurve, NurbsSurface
from ..geom.trim import TrimLoop, TrimmedSurface
from .atomic import atomic_path
from .textfiles import read_text

__all__ = ["SurfaceModel", "read_surfaces", "write_surfaces", "model_from_dict", "model_to_dict"]

FORMAT = "envshade-surfaces"
VERSION = 1
#: Deepest nesting of lists and objects read (a valid file needs 7: surfaces, a surface, trims,
#: a loop, a piece, points, a point); deeper input is refused before it is parsed.
MAX_DEPTH = 32
#: Largest magnitude of a coordinate or knot (beyond it, squares and sums lose all precision).
MAX_COORD = 1e15
#: Weights lie in [1 / MAX_WEIGHT_RATIO, MAX_WEIGHT_RATIO].
MAX_WEIGHT_RATIO = 1e12

#: The fields each kind of object may hold (anything else is an error).
_ALLOWED = {
    "document": frozenset({"format", "version", "surfaces", "curves"}),
    "nurbs surface": frozenset(
        {"type", "degree_u", "degree_v", "knots_u", "knots_v", "control_points", "weights", "trims"}
    ),
    "bezier surface": frozenset({"type", "control_points", "weights", "trims"}),
    "nurbs curve": frozenset({"type", "degree", "knots", "control_points", "weights"}),
    "polyline": frozenset({"type", "points"}),
}
_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_LITERAL = re.compile(r"\b(?:true|false)\b")


@dataclass
class SurfaceModel:
    """What a surface file holds: trimmed (or untrimmed) surfaces and free curves."""

    surfaces: list[TrimmedSurface] = field(default_factory=list)
    curves: list[NurbsCurve] = field(default_factory=list)


class _Bad(Exception):
    """A field error: where (a JSON path) and what."""

    def __init__(self, where: str, what: str) -> None:
        super().__init__(f"{where}: {what}")
        self.where, self.what = where, what


_FIELDS = (
    "knots_u",
    "knots_v",
    "knots",
    "weights",
    "control_points",
    "degree_u",
    "degree_v",
    "degree",
)


def _wrap(where: str, exc: EnvshadeError) -> _Bad:
    """Turn a geometry validation message 'field: problem' into one at 'where.field'."""
    msg = str(exc)
    for f in _FIELDS:
        if msg.startswith(f + ":") or msg.startswith(f + "["):
            return _Bad(f"{where}.{msg.split(':', 1)[0]}", msg.split(":", 1)[1].strip())
    return _Bad(where, msg)


def _get(obj: dict[str, Any], key: str, where: str) -> Any:
    if key not in obj:
        raise _Bad(where, f"missing field '{key}'")
    return obj[key]


def _int(obj: dict[str, Any], key: str, where: str) -> int:
    v = _get(obj, key, where)
    if isinstance(v, bool) or not isinstance(v, int):
        raise _Bad(f"{where}.{key}", f"must be an integer, got {json.dumps(v)[:40]}")
    return v


def _keys(d: dict[str, Any], kind: str, where: str) -> None:
    bad = sorted(str(k) for k in set(d) - _ALLOWED[kind])
    if bad:
        raise _Bad(
            f"{where}.{bad[0]}" if where != "document" else bad[0],
            f"unknown field in a {kind} (allowed: {', '.join(sorted(_ALLOWED[kind]))})",
        )


def _array(
    value: Any, where: str, ndim: int, last: int | None = None, bound: float = MAX_COORD
) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (ValueError, TypeError, OverflowError):
        raise _Bad(where, "must be a (nested) list of numbers of equal lengths") from None
    if a.ndim != ndim or (last is not None and a.shape[-1] != last) or 0 in a.shape:
        want = f"{ndim}-level nested list" + (f" ending in {last} numbers" if last else "")
        raise _Bad(where, f"must be a {want}, got shape {a.shape}")
    msg = nonfinite_message(where, a)
    if msg:
        raise _Bad(where, msg.replace(f" in {where}", ""))
    if np.abs(a).max() > bound:
        first = tuple(int(i) for i in np.unravel_index(int(np.argmax(np.abs(a) > bound)), a.shape))
        raise _Bad(where, f"values must lie within ±{bound:g} (index {first}: {a[first]:g})")
    return a


def _weights(value: Any, where: str, ndim: int) -> np.ndarray | None:
    if value is None:
        return None
    w = _array(value, where, ndim, bound=MAX_WEIGHT_RATIO)
    lo = 1.0 / MAX_WEIGHT_RATIO
    if np.any((w > 0) & (w < lo)):
        first = tuple(int(i) for i in np.argwhere((w > 0) & (w < lo))[0])
        raise _Bad(where, f"weights must be at least {lo:g} (index {first}: {w[first]:g})")
    return w


def _obj(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise _Bad(where, "must be an object")
    return value


def _curve(d: Any, where: str, dim: int | None = None) -> NurbsCurve:
    d = _obj(d, where)
    kind = d.get("type", "nurbs")
    if kind != "nurbs":
        raise _Bad(f"{where}.type", f"unknown curve type {kind!r} (expected 'nurbs')")
    _keys(d, "nurbs curve", where)
    deg = _int(d, "degree", where)
    kn = _array(_get(d, "knots", where), f"{where}.knots", 1)
    cp = _array(_get(d, "control_points", where), f"{where}.control_points", 2, dim)
    wa = _weights(d.get("weights"), f"{where}.weights", 1)
    try:
        return NurbsCurve(deg, kn, cp, wa)
    except EnvshadeError as exc:
        raise _wrap(where, exc) from None


def _piece(d: Any, where: str) -> NurbsCurve | np.ndarray:
    d = _obj(d, where)
    kind = d.get("type", "nurbs")
    if kind == "polyline":
        _keys(d, "polyline", where)
        return _array(_get(d, "points", where), f"{where}.points", 2, 2)
    if kind == "nurbs":
        return _curve(d, where, 2)
    raise _Bad(f"{where}.type", f"unknown trim piece type {kind!r} (expected nurbs or polyline)")


def _surface(d: Any, where: str) -> TrimmedSurface:
    d = _obj(d, where)
    kind = d.get("type", "nurbs")
    if kind in ("nurbs", "bezier"):
        _keys(d, f"{kind} surface", where)
    if kind == "nurbs":
        pu, pv = _int(d, "degree_u", where), _int(d, "degree_v", where)
        ku = _array(_get(d, "knots_u", where), f"{where}.knots_u", 1)
        kv = _array(_get(d, "knots_v", where), f"{where}.knots_v", 1)
        cp = _array(_get(d, "control_points", where), f"{where}.control_points", 3, 3)
        wa = _weights(d.get("weights"), f"{where}.weights", 2)
        try:
            srf = NurbsSurface(pu, pv, ku, kv, cp, wa)
        except EnvshadeError as exc:
            raise _wrap(where, exc) from None
    elif kind == "bezier":
        cp = _array(_get(d, "control_points", where), f"{where}.control_points", 3, 3)
        wa = _weights(d.get("weights"), f"{where}.weights", 2)
        p, q = cp.shape[0] - 1, cp.shape[1] - 1
        if p < 1 or q < 1:
            raise _Bad(f"{where}.control_points", "a Bézier patch needs at least 2 x 2 points")
        ku = np.r_[np.zeros(p + 1), np.ones(p + 1)]
        kv = np.r_[np.zeros(q + 1), np.ones(q + 1)]
        try:
            srf = NurbsSurface(p, q, ku, kv, cp, wa)
        except EnvshadeError as exc:
            raise _wrap(where, exc) from None
    else:
        raise _Bad(f"{where}.type", f"unknown surface type {kind!r} (expected nurbs or bezier)")
    loops = []
    trims = d.get("trims", [])
    if not isinstance(trims, list):
        raise _Bad(f"{where}.trims", "must be a list of loops")
    for li, lp in enumerate(trims):
        lw = f"{where}.trims[{li}]"
        if not isinstance(lp, list) or not lp:
            raise _Bad(lw, "a loop must be a non-empty list of pieces")
        pieces = [_piece(pc, f"{lw}[{k}]") for k, pc in enumerate(lp)]
        try:
            loops.append(TrimLoop(pieces))
        except EnvshadeError as exc:
            raise _Bad(lw, str(exc)) from None
    try:
        return TrimmedSurface(srf, tuple(loops))
    except EnvshadeError as exc:
        raise _Bad(f"{where}.trims", str(exc)) from None


def model_from_dict(doc: Any) -> SurfaceModel:
    """Validate a parsed document and build the model (errors name the JSON path)."""
    doc = _obj(doc, "document")
    _keys(doc, "document", "document")
    fmt = doc.get("format", FORMAT)
    if fmt != FORMAT:
        raise _Bad("format", f"must be {FORMAT!r}, got {fmt!r}")
    ver = doc.get("version", VERSION)
    if ver != VERSION:
        raise _Bad("version", f"unsupported version {ver!r} (this reader knows {VERSION})")
    srfs = doc.get("surfaces", [])
    crvs = doc.get("curves", [])
    if not isinstance(srfs, list):
        raise _Bad("surfaces", "must be a list")
    if not isinstance(crvs, list):
        raise _Bad("curves", "must be a list")
    model = SurfaceModel(
        [_surface(s, f"surfaces[{i}]") for i, s in enumerate(srfs)],
        [_curve(c, f"curves[{i}]") for i, c in enumerate(crvs)],
    )
    if not model.surfaces and not model.curves:
        raise _Bad("surfaces", "the file holds no surfaces and no curves")
    return model


def _check_depth(text: str, p: Path) -> None:
    """Refuse nesting deeper than MAX_DEPTH before parsing (json recurses once per level)."""
    bare = _STRING.sub('""', text).encode("utf-8", "replace")  # brackets in strings do not count
    b = np.frombuffer(bare, np.uint8)
    step = (b == ord("[")).astype(np.int32) + (b == ord("{")) - (b == ord("]")) - (b == ord("}"))
    depth = np.cumsum(step, dtype=np.int32)
    if depth.size and depth.max() > MAX_DEPTH:
        at = int(np.argmax(depth > MAX_DEPTH))
        line = bare.count(b"\n", 0, at) + 1
        raise EnvshadeError(
            f"{p}: JSON nested deeper than {MAX_DEPTH} levels (at line {line}); "
            "a surface file needs at most 7"
        )


def _find_bool(doc: Any, where: str = "") -> str | None:
    """The JSON path of the first true/false in ``doc`` (no field of the format is boolean)."""
    stack = [(doc, where)]
    while stack:
        v, w = stack.pop()
        if isinstance(v, bool):
            return w or "document"
        if isinstance(v, dict):
            stack.extend((x, f"{w}.{k}" if w else str(k)) for k, x in reversed(v.items()))
        elif isinstance(v, list):
            stack.extend((x, f"{w}[{i}]") for i, x in reversed(list(enumerate(v))))
    return None


def read_surfaces(path: str | os.PathLike[str]) -> SurfaceModel:
    """Read a surface JSON file; one-line EnvshadeError naming the file and field on bad input."""
    p = Path(path)
    text = read_text(p)
    _check_depth(text, p)
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise EnvshadeError(
            f"{p}: malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    except (ValueError, RecursionError) as exc:  # an integer of over 4300 digits, say
        raise EnvshadeError(f"{p}: malformed JSON ({' '.join(str(exc).split())[:120]})") from None
    if _LITERAL.search(_STRING.sub('""', text)):
        where = _find_bool(doc)
        if where is not None:
            raise EnvshadeError(f"{p}: {where}: true/false is not a number")
    try:
        return model_from_dict(doc)
    except _Bad as exc:
        raise EnvshadeError(f"{p}: {exc.where}: {exc.what}") from None


def _curve_dict(c: NurbsCurve) -> dict[str, Any]:
    d: dict[str, Any] = {
        "type": "nurbs",
        "degree": c.degree,
        "knots": c.knots.tolist(),
        "control_points": c.control_points.tolist(),
    }
    if c.is_rational:
        d["weights"] = c.weights.tolist()
    return d


def _surface_dict(ts: TrimmedSurface | NurbsSurface) -> dict[str, Any]:
    t = ts if isinstance(ts, TrimmedSurface) else TrimmedSurface(ts)
    s = t.surface
    d: dict[str, Any] = {
        "type": "nurbs",
        "degree_u": s.degree_u,
        "degree_v": s.degree_v,
        "knots_u": s.knots_u.tolist(),
        "knots_v": s.knots_v.tolist(),
        "control_points": s.control_points.tolist(),
    }
    if s.is_rational:
        d["weights"] = s.weights.tolist()
    if t.loops:
        d["trims"] = [
            [
                _curve_dict(pc)
                if isinstance(pc, NurbsCurve)
                else {"type": "polyline", "points": np.asarray(pc).tolist()}
                for pc in lp.pieces
            ]
            for lp in t.loops
        ]
    return d


def model_to_dict(
    surfaces: Sequence[TrimmedSurface | NurbsSurface] | SurfaceModel,
    curves: Sequence[NurbsCurve] = (),
) -> dict[str, Any]:
    """The JSON document (a dict) for surfaces and curves."""
    if isinstance(surfaces, SurfaceModel):
        curves = surfaces.curves
        surfaces = surfaces.surfaces
    doc: dict[str, Any] = {"format": FORMAT, "version": VERSION}
    doc["surfaces"] = [_surface_dict(s) for s in surfaces]
    if curves:
        doc["curves"] = [_curve_dict(c) for c in curves]
    return doc


def write_surfaces(
    path: str | os.PathLike[str],
    surfaces: Sequence[TrimmedSurface | NurbsSurface] | SurfaceModel,
    curves: Sequence[NurbsCurve] = (),
) -> Path:
    """Write surfaces (and curves) as envshade surface JSON, atomically. Numbers keep full
    float64 precision (repr round-trip)."""
    doc = model_to_dict(surfaces, curves)
    p = Path(path)
    with atomic_path(p) as tmp:
        tmp.write_text(json.dumps(doc, indent=1) + "\n")
    return p
