"""Trim loops in parameter space, their validation and region queries.

A trim loop is a closed chain of pieces in the (u, v) plane, each a 2-D :class:`NurbsCurve` or
a polyline (k, 2). Outer loops run counter-clockwise and holes clockwise (``conventions.py``);
the region kept is where the winding numbers of all loops add up to more than zero, so a
point inside an outer loop and inside one of its holes is cut away.

Validation (shapely/GEOS, on the loops sampled at their knots and 64 points per piece):

* a loop (:class:`TrimLoop`) is closed, encloses an area, repeats no point consecutively and
  does not cross or touch itself;
* the loops of a surface (:class:`TrimmedSurface`) neither cross nor touch one another, none
  appears twice, each overlaps the surface's domain, and the nesting matches the orientation:
  a loop inside an even number of others is an outer loop (counter-clockwise), inside an odd
  number a hole (clockwise).

Loops may run along the domain's edges, touch them or cross them; the part outside the domain
is clipped away by the tessellator (:func:`~envshade.geom.trim.tessellate_trimmed`). Errors
name the loop, the problem and where it is, in one line.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import ArrayLike, NDArray

from ..checks import nonfinite_message
from ..errors import EnvshadeError
from .nurbs import NurbsCurve, NurbsSurface

__all__ = ["TrimLoop", "TrimmedSurface", "winding_numbers", "crosses_domain", "region_fraction"]

F64 = NDArray[np.float64]
Piece = NurbsCurve | NDArray[np.float64]

#: Loops smaller than this fraction of the domain are refused (below it, rounding decides).
MIN_LOOP_FRACTION = 1e-9


def _piece_eval(piece: Piece, t: F64) -> F64:
    """Point of a piece at t in [0, 1] (fraction of its domain): (n, 2)."""
    if isinstance(piece, NurbsCurve):
        a, b = piece.domain
        return piece.evaluate(a + np.clip(t, 0.0, 1.0) * (b - a))
    k = len(piece) - 1
    s = np.clip(t, 0.0, 1.0) * k
    i = np.minimum(s.astype(np.int64), k - 1)
    f = (s - i)[:, None]
    return piece[i] * (1.0 - f) + piece[i + 1] * f


def _piece_breaks(piece: Piece) -> F64:
    """Initial fractions of a piece: its knots (4 per span) or its polyline vertices."""
    if isinstance(piece, NurbsCurve):
        a, b = piece.domain
        kn = (np.unique(piece.knots[piece.degree : len(piece.knots) - piece.degree]) - a) / (b - a)
        sub = 4 if piece.degree > 1 else 1
        f = (kn[:-1, None] + np.diff(kn)[:, None] * (np.arange(sub) / sub)).ravel()
        return np.concatenate([f, [1.0]])
    return np.linspace(0.0, 1.0, len(piece))


class TrimLoop:
    """A closed loop of trim pieces in parameter space.

    pieces : sequence of 2-D NurbsCurve or (k, 2) polylines, each starting where the previous
    one ends; the last ends where the first starts (within ``gap`` in parameter units).
    """

    def __init__(self, pieces: Sequence[NurbsCurve | ArrayLike], gap: float = 1e-9) -> None:
        ps: list[Piece] = []
        for i, p in enumerate(pieces):
            if isinstance(p, NurbsCurve):
                if p.dim != 2:
                    raise EnvshadeError(f"trim curve {i}: must be 2-D (u, v), got dim {p.dim}")
                ps.append(p)
            else:
                a = np.asarray(p, dtype=np.float64)
                if a.ndim != 2 or a.shape[1] != 2 or len(a) < 2:
                    raise EnvshadeError(f"trim polyline {i}: must be (k >= 2, 2), got {a.shape}")
                msg = nonfinite_message(f"trim polyline {i}", a)
                if msg:
                    raise EnvshadeError(msg)
                rep = np.flatnonzero(np.all(a[1:] == a[:-1], axis=1))
                if len(rep):
                    raise EnvshadeError(
                        f"trim polyline {i} repeats the point {_at(a[rep[0]])} (vertices "
                        f"{rep[0]} and {rep[0] + 1}; {len(rep)} repeat{'s' if len(rep) > 1 else ''}"
                        " in all): consecutive points must differ"
                    )
                ps.append(a)
        if not ps:
            raise EnvshadeError("trim loop: has no pieces")
        ends = [
            (_piece_eval(p, np.array([0.0]))[0], _piece_eval(p, np.array([1.0]))[0]) for p in ps
        ]
        span = max(float(np.ptp(np.concatenate([e for pair in ends for e in pair]).reshape(-1, 2),
                                axis=0).max()), 1.0)  # fmt: skip
        for i in range(len(ps)):
            e, s = ends[i][1], ends[(i + 1) % len(ps)][0]
            if np.linalg.norm(e - s) > gap * span:
                what = "the first piece's start" if i == len(ps) - 1 else f"piece {i + 1}'s start"
                raise EnvshadeError(
                    f"trim loop is open: piece {i} ends at ({e[0]:g}, {e[1]:g}) but {what} is at "
                    f"({s[0]:g}, {s[1]:g})"
                )
        self.pieces: tuple[Piece, ...] = tuple(ps)
        poly, piece = self._samples(64)
        if len(poly) < 3 or abs(_signed_area(poly)) < 1e-300:
            raise EnvshadeError("trim loop encloses no area")
        _check_ring(poly, piece)

    def _samples(self, per_piece: int) -> tuple[F64, NDArray[np.int64]]:
        """The closed polyline (m, 2) and the piece of each of its points (m,)."""
        out, piece = [], []
        for k, p in enumerate(self.pieces):
            br = _piece_breaks(p)
            t = np.unique(np.concatenate([br, np.linspace(0.0, 1.0, per_piece + 1)]))
            out.append(_piece_eval(p, t[:-1]))
            piece.append(np.full(len(t) - 1, k))
        return np.concatenate(out), np.concatenate(piece)

    def polyline(self, per_piece: int = 64) -> F64:
        """(m, 2) closed polyline (first point not repeated) sampling every piece."""
        return self._samples(per_piece)[0]

    @property
    def is_outer(self) -> bool:
        """True for a counter-clockwise (outer) loop, False for a clockwise hole."""
        return _signed_area(self.polyline(64)) > 0

    def area(self) -> float:
        """Signed area in parameter space (positive for outer loops), from a fine polyline."""
        return _signed_area(self.polyline(512))


def _signed_area(poly: F64) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def winding_numbers(points: ArrayLike, polygons: Sequence[F64]) -> NDArray[np.int64]:
    """Sum of winding numbers of closed polygons around points (Sunday's crossing rule).

    points (m, 2); polygons: (k_i, 2) each, implicitly closed. Returns (m,) int; with outer
    loops counter-clockwise and holes clockwise, a point is in the region when it is > 0.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    total = np.zeros(len(pts), dtype=np.int64)
    for poly in polygons:
        a = poly
        b = np.roll(poly, -1, axis=0)
        chunk = max(1, 4_000_000 // max(len(a), 1))
        for s in range(0, len(pts), chunk):  # bounded memory; each chunk is one array op
            p = pts[s : s + chunk, None, :]
            ay, by = a[None, :, 1], b[None, :, 1]
            cross = (b[None, :, 0] - a[None, :, 0]) * (p[..., 1] - ay) - (
                p[..., 0] - a[None, :, 0]
            ) * (by - ay)
            up = (ay <= p[..., 1]) & (by > p[..., 1]) & (cross > 0)
            down = (ay > p[..., 1]) & (by <= p[..., 1]) & (cross < 0)
            total[s : s + chunk] += up.sum(axis=1) - down.sum(axis=1)
    return total


@dataclass(frozen=True)
class TrimmedSurface:
    """A surface and the trim loops that cut it (empty: the whole domain)."""

    surface: NurbsSurface
    loops: tuple[TrimLoop, ...] = ()

    def __post_init__(self) -> None:
        _check_loops(self)

    def contains(self, u: ArrayLike, v: ArrayLike, per_piece: int = 256) -> NDArray[np.bool_]:
        """Whether parameter points are inside the trimmed region, (n,) bool."""
        uu = np.asarray(u, dtype=np.float64).ravel()
        vv = np.asarray(v, dtype=np.float64).ravel()
        (a0, a1), (b0, b1) = self.surface.domain
        inside = (uu >= a0) & (uu <= a1) & (vv >= b0) & (vv <= b1)
        if not self.loops:
            return inside
        polys = [lp.polyline(per_piece) for lp in self.loops]
        return inside & (winding_numbers(np.stack([uu, vv], -1), polys) > 0)


def _at(p: ArrayLike) -> str:
    q = np.asarray(p, dtype=np.float64).ravel()
    return f"({q[0]:.6g}, {q[1]:.6g})"


def _check_ring(poly: F64, piece: NDArray[np.int64]) -> None:
    """Refuse repeated consecutive points and self-crossings of one sampled loop."""
    ext = float(np.ptp(poly, axis=0).max()) if len(poly) else 0.0
    step = np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)
    rep = step <= 1e-12 * ext
    if ext == 0.0 or len(poly) < 3:
        raise EnvshadeError("trim loop encloses no area")
    if np.any(rep):
        k = int(np.argmax(rep))
        raise EnvshadeError(
            f"trim loop repeats the point {_at(poly[k])} (piece {int(piece[k])}): consecutive "
            "points must differ"
        )
    ring = shapely.linearrings(poly)
    if not shapely.is_simple(ring):
        reason = shapely.is_valid_reason(shapely.polygons(ring))
        m = re.search(r"\[([-+0-9.eEinf]+) ([-+0-9.eEinf]+)\]", str(reason))
        where = f" at ({float(m[1]):.6g}, {float(m[2]):.6g})" if m else ""
        raise EnvshadeError(f"trim loop crosses or touches itself{where}")


def _domain_box(srf: NurbsSurface, grow: float = 0.0) -> shapely.Polygon:
    (a0, a1), (b0, b1) = srf.domain
    e = grow * max(a1 - a0, b1 - b0)
    return shapely.box(a0 - e, b0 - e, a1 + e, b1 + e)


def _domain_text(srf: NurbsSurface) -> str:
    (a0, a1), (b0, b1) = srf.domain
    return f"[{a0:g}, {a1:g}] x [{b0:g}, {b1:g}]"


def _check_loops(ts: TrimmedSurface) -> None:
    """Refuse loops that cross, touch or repeat one another, lie outside the domain, or whose
    orientation contradicts their nesting (see the module docstring)."""
    if not ts.loops:
        return
    for i, lp in enumerate(ts.loops):
        if not isinstance(lp, TrimLoop):
            raise TypeError(f"trim loop {i} must be a TrimLoop, not {type(lp).__name__}")
    srf = ts.surface
    (a0, a1), (b0, b1) = srf.domain
    size = max(a1 - a0, b1 - b0)
    polys = [lp.polyline(64) for lp in ts.loops]
    rings = [shapely.linearrings(p) for p in polys]
    areas = shapely.area(shapely.intersection(shapely.polygons(rings), _domain_box(srf)))
    for i, p in enumerate(polys):
        if float(np.ptp(p, axis=0).max()) < MIN_LOOP_FRACTION * size:
            raise EnvshadeError(
                f"trim loop {i} spans {float(np.ptp(p, axis=0).max()):.3g}, less than "
                f"{MIN_LOOP_FRACTION:g} of the domain {_domain_text(srf)}"
            )
        if areas[i] <= 1e-12 * size * size:
            raise EnvshadeError(f"trim loop {i} lies outside the domain {_domain_text(srf)}")
    tree = shapely.STRtree(rings)
    qi, qj = tree.query(rings, predicate="intersects")
    keep = qi < qj
    for i, j in zip(qi[keep].tolist(), qj[keep].tolist(), strict=True):
        if shapely.hausdorff_distance(rings[i], rings[j]) <= 1e-9 * size:
            raise EnvshadeError(f"trim loop {j} duplicates loop {i}")
        where = _at(shapely.get_coordinates(shapely.intersection(rings[i], rings[j]))[0])
        raise EnvshadeError(f"trim loops {i} and {j} cross or touch at {where}")
    # Nesting: the number of other loops around each loop's first point.
    pi, pj = shapely.STRtree(shapely.polygons(rings)).query(
        shapely.points([p[0] for p in polys]), predicate="within"
    )
    depth = np.bincount(pi, minlength=len(polys))
    for k, lp in enumerate(ts.loops):
        if lp.is_outer == (depth[k] % 2 == 0):
            continue
        around = pj[pi == k]
        if len(around) == 0:
            raise EnvshadeError(
                f"trim loop {k} runs clockwise (a hole) but lies inside no other loop; outer "
                "loops run counter-clockwise"
            )
        parent = int(around[np.argmax(depth[around])])
        if depth[k] % 2:
            raise EnvshadeError(
                f"trim loop {k} lies inside outer loop {parent}, so it is a hole, but it runs "
                "counter-clockwise; holes run clockwise"
            )
        raise EnvshadeError(
            f"trim loop {k} lies inside hole {parent}, so it is an outer loop (an island), but "
            "it runs clockwise; outer loops run counter-clockwise"
        )


def crosses_domain(ts: TrimmedSurface) -> bool:
    """Whether some loop leaves the surface's domain (by more than 1e-9 of its size)."""
    box = _domain_box(ts.surface, 1e-9)
    return any(not shapely.contains(box, shapely.linearrings(lp.polyline(64))) for lp in ts.loops)


def region_fraction(ts: TrimmedSurface) -> float:
    """Area of the trimmed region inside the domain over the domain's area (sampled loops)."""
    box = _domain_box(ts.surface)
    if not ts.loops:
        return 1.0
    from functools import reduce

    polys = [shapely.polygons(lp.polyline(64)) for lp in ts.loops]
    region = shapely.intersection(reduce(shapely.symmetric_difference, polys), box)
    return float(shapely.area(region) / box.area)
