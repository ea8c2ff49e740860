"""Bounded tessellation: input checks, tolerance floors and a triangle budget, before any work.

Every tessellation is planned before it starts (:func:`plan`):

1. **Control nets.** Coordinates must be finite and within +-``MAX_COORD`` (squared distances
   of larger ones overflow), and the weights of a rational surface may span at most
   ``MAX_WEIGHT_RATIO`` (a weight of 1e-300 beside weights of 1 makes the surface jump within a
   parameter interval no grid resolves). Refusals name the surface, the count and the first
   index.
2. **Floors.** ``tol`` must be at least ``TOL_FLOOR`` (1e-6) times the diagonal of the model's
   control-point bounding box, and ``max_angle`` at least ``ANGLE_FLOOR`` (0.1 degrees): below
   them the error measure itself is rounding noise and refinement never ends.
3. **Triangle budget.** The number of triangles is estimated from the surfaces' second
   derivatives (chordal error of an interval of length h is |S''| h^2 / 8, so a direction
   needs the integral of sqrt(max |S''| / 8 tol) intervals; with ``max_angle`` the turning of
   the normals divided by the angle) on a sub-grid of every knot span, for the rectilinear
   grids of :func:`~envshade.geom.tessellate.refine_grids`, times the trimmed fraction of each
   domain. More than ``max_triangles``, or more memory than
   :func:`envshade.limits.check_memory` allows, is refused with a tolerance that fits.

The refiners also stop at the budget while working (the estimate can be low), raising
:class:`BudgetExceeded` rather than running on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..checks import nonfinite_message
from ..errors import EnvshadeError
from ..limits import check_memory, memory_budget
from .chordal import surface_normals_grid
from .nurbs import NurbsSurface

__all__ = [
    "MAX_COORD",
    "MAX_WEIGHT_RATIO",
    "TOL_FLOOR",
    "ANGLE_FLOOR",
    "DEFAULT_MAX_TRIANGLES",
    "BudgetExceeded",
    "Names",
    "check_control_nets",
    "tolerance_floor",
    "estimate_triangles",
    "plan",
]

F64 = NDArray[np.float64]

#: Largest control-point coordinate accepted (model units).
MAX_COORD = 1e100
#: Largest ratio of the largest to the smallest weight of one surface.
MAX_WEIGHT_RATIO = 1e10
#: Smallest tolerance, as a fraction of the control points' bounding-box diagonal.
TOL_FLOOR = 1e-6
#: Smallest normal tolerance (radians).
ANGLE_FLOOR = math.radians(0.1)
#: Default triangle budget of one tessellation.
DEFAULT_MAX_TRIANGLES = 5_000_000
#: Peak bytes per output triangle while refining and meshing (grids, caches, Delaunay, mesh).
BYTES_PER_TRIANGLE = 600


class BudgetExceeded(EnvshadeError):
    """Refinement reached the triangle budget before the tolerance was met."""


@dataclass(frozen=True)
class Names:
    """How the options appear in messages: Python keywords or command-line options."""

    tol: str = "tol"
    max_angle: str = "max_angle"
    max_triangles: str = "max_triangles"
    sep: str = "="
    degrees: bool = False  # angles shown in degrees (the command line) or radians

    def show(self, name: str, value: float) -> str:
        """'tol=0.001' or '--tol 0.001' (angles in the units of the interface)."""
        if name == self.max_angle:
            value = math.degrees(value) if self.degrees else value
        return (
            f"{name}{self.sep}{value:.3g}"
            if isinstance(value, float)
            else f"{name}{self.sep}{value}"
        )


PYTHON = Names()
CLI = Names("--tol", "--max-angle", "--max-triangles", " ", True)


def check_control_nets(surfaces: Sequence[NurbsSurface]) -> None:
    """Refuse non-finite or huge control points and weights that span too much, naming them."""
    for i, s in enumerate(surfaces):
        cp = s.control_points
        msg = nonfinite_message(f"surfaces[{i}] control_points", cp)
        if msg:
            raise EnvshadeError(msg)
        big = np.abs(cp) > MAX_COORD
        if np.any(big):
            n = int(big.sum())
            at = tuple(int(k) for k in np.argwhere(big)[0])
            raise EnvshadeError(
                f"{n} control-point coordinate{'s' if n > 1 else ''} of surfaces[{i}] beyond "
                f"+-{MAX_COORD:g} (first at index {at}: {cp[at]:g}); scale the model down"
            )
        if s.is_rational:
            w = s.weights
            lo, hi = (
                np.unravel_index(np.argmin(w), w.shape),
                np.unravel_index(np.argmax(w), w.shape),
            )
            if w[hi] > MAX_WEIGHT_RATIO * w[lo]:
                n = int(np.count_nonzero(w < w[hi] / MAX_WEIGHT_RATIO))
                raise EnvshadeError(
                    f"surfaces[{i}] weights span {w[hi] / w[lo]:.3g} (from {w[lo]:g} at "
                    f"{tuple(int(k) for k in lo)} to {w[hi]:g} at {tuple(int(k) for k in hi)}; "
                    f"{n} weight{'s' if n > 1 else ''} below 1/{MAX_WEIGHT_RATIO:g} of the "
                    f"largest), more than the {MAX_WEIGHT_RATIO:g} a tessellation can resolve"
                )


def model_size(surfaces: Sequence[NurbsSurface]) -> float:
    """Diagonal of the bounding box of all control points (model units)."""
    pts = np.concatenate([s.control_points.reshape(-1, s.dim) for s in surfaces])
    return float(np.linalg.norm(np.ptp(pts, axis=0)))


def tolerance_floor(surfaces: Sequence[NurbsSurface]) -> float:
    """The smallest chordal tolerance accepted: ``TOL_FLOOR`` x the model's diagonal."""
    return TOL_FLOOR * max(model_size(surfaces), 1e-300)


def _samples(knots: F64, degree: int) -> F64:
    """Sample parameters: every knot span cut into 2 to 8 pieces (~512 in all when spans allow)."""
    kn = np.unique(knots[degree : len(knots) - degree])
    m = max(2, min(8, 512 // max(len(kn) - 1, 1)))
    f = np.arange(m) / m
    return np.concatenate([(kn[:-1, None] + np.diff(kn)[:, None] * f).ravel(), kn[-1:]])


def _angles(a: F64, b: F64) -> F64:
    return np.arccos(np.clip(np.einsum("...x,...x->...", a, b), -1.0, 1.0))


@dataclass
class _Demand:
    """Per surface and direction, per sample interval: chord coefficient and normal turning.

    intervals needed along a direction = sum_i max(chord_i / sqrt(tol), turn_i / max_angle, 1/m)
    """

    chord_u: F64
    turn_u: F64
    chord_v: F64
    turn_v: F64
    spans_u: int
    spans_v: int


def _at_samples(sd: F64, t: F64, knots: F64, axis: int) -> F64:
    """Second differences at interior samples (len(t) - 2 along ``axis``) placed at all samples,
    zero at knots (where they straddle a span boundary)."""
    shape = list(sd.shape)
    shape[axis] = 1
    out = np.concatenate([np.zeros(shape), sd, np.zeros(shape)], axis=axis)
    keep = ~np.isin(t, knots)
    return out * (keep[:, None] if axis == 0 else keep[None, :])


def _demand(s: NurbsSurface, need_turn: bool) -> _Demand:
    us, vs = _samples(s.knots_u, s.degree_u), _samples(s.knots_v, s.degree_v)
    hu, hv = np.diff(us), np.diff(vs)
    with np.errstate(all="ignore"):
        p = s.evaluate_grid(us, vs)  # (nu, nv, 3)
        # Second derivatives by second differences (exact for quadratics), at the samples.
        du = np.diff(p, axis=0) / hu[:, None, None]
        dv = np.diff(p, axis=1) / hv[None, :, None]
        a = np.linalg.norm(np.diff(du, axis=0), axis=-1) / (0.5 * (hu[1:] + hu[:-1]))[:, None]
        b = np.linalg.norm(np.diff(dv, axis=1), axis=-1) / (0.5 * (hv[1:] + hv[:-1]))[None, :]
        c = np.linalg.norm(np.diff(du, axis=1), axis=-1) / hv[None, :]  # (nu-1, nv-1) cells
    # At knots the parametrisation may have a corner (double knots of circles): second
    # differences there measure the jump, not the curvature, so interior samples only.
    a = _at_samples(np.nan_to_num(a), us, s.knots_u, 0)
    b = _at_samples(np.nan_to_num(b), vs, s.knots_v, 1)
    c = np.nan_to_num(c)
    # The largest second derivative over each interval (both ends) and across the other
    # direction: the grid is rectilinear, so a column is as fine as its worst cell needs.
    au = np.maximum(a[1:], a[:-1]).max(axis=1) + c.max(axis=1)
    bv = np.maximum(b[:, 1:], b[:, :-1]).max(axis=0) + c.max(axis=0)
    chord_u = hu * np.sqrt(au / 7.2)  # 7.2 = 8 x the 0.9 tol target
    chord_v = hv * np.sqrt(bv / 7.2)
    turn_u, turn_v = np.zeros(len(us) - 1), np.zeros(len(vs) - 1)
    if need_turn:
        n = surface_normals_grid(s, us, vs)  # collapsed edges (poles) get their limit
        turn_u = np.nan_to_num(_angles(n[1:], n[:-1])).max(axis=1)
        turn_v = np.nan_to_num(_angles(n[:, 1:], n[:, :-1])).max(axis=0)
    # The refiner starts from the knot spans, halved in curved directions.
    nk_u = (len(np.unique(s.knots_u)) - 1) * (2 if s.degree_u > 1 else 1)
    nk_v = (len(np.unique(s.knots_v)) - 1) * (2 if s.degree_v > 1 else 1)
    return _Demand(chord_u, turn_u, chord_v, turn_v, max(nk_u, 1), max(nk_v, 1))


def _intervals(chord: F64, turn: F64, spans: int, tol: float, max_angle: float | None) -> float:
    # Calibrated on spheres, cylinders and Bezier bumps (the estimate is within 2x of the
    # refiner's counts): the refiner also bounds the errors and normal angles across cell
    # diagonals, and bisection lands between h/2 and h of the spacing needed.
    need = 1.6 * chord / math.sqrt(tol)
    if max_angle is not None:
        need = np.maximum(need, 2.0 * turn / max_angle)
    return max(math.ceil(float(need.sum())), float(spans))


def estimate_triangles(
    surfaces: Sequence[NurbsSurface],
    tol: float,
    max_angle: float | None = None,
    fractions: Sequence[float] | None = None,
) -> int:
    """Estimated triangles of tessellating ``surfaces`` to ``tol`` (and ``max_angle``).

    fractions : per surface, the trimmed fraction of its parameter domain (1 when untrimmed).
    """
    demands = [_demand(s, max_angle is not None) for s in surfaces]
    return _total(demands, tol, max_angle, fractions)


def _total(
    demands: Sequence[_Demand],
    tol: float,
    max_angle: float | None,
    fractions: Sequence[float] | None,
) -> int:
    total = 0.0
    for k, dm in enumerate(demands):
        nu = _intervals(dm.chord_u, dm.turn_u, dm.spans_u, tol, max_angle)
        nv = _intervals(dm.chord_v, dm.turn_v, dm.spans_v, tol, max_angle)
        f = 1.0 if fractions is None else min(1.0, max(fractions[k], 0.0)) + 0.05
        total += 2.0 * nu * nv * min(f, 1.0)
    return int(min(total, 1e18))


def plan(
    surfaces: Sequence[NurbsSurface],
    tol: float,
    max_angle: float | None = None,
    max_triangles: int = DEFAULT_MAX_TRIANGLES,
    fractions: Sequence[float] | None = None,
    names: Names = PYTHON,
) -> int:
    """Check a tessellation before it starts; returns the estimated triangle count.

    Raises EnvshadeError for bad control nets, ``tol`` below the floor, ``max_angle`` below
    ``ANGLE_FLOOR``, or an estimate over ``max_triangles`` or the memory budget; each message
    names a value that works.
    """
    surfs = list(surfaces)
    if not surfs:
        raise EnvshadeError("nothing to tessellate: no surfaces")
    check_control_nets(surfs)
    if not (isinstance(tol, int | float) and math.isfinite(tol) and tol > 0):
        raise EnvshadeError(f"{names.tol} must be a positive number, got {tol}")
    if max_angle is not None and not max_angle >= ANGLE_FLOOR:
        raise EnvshadeError(
            f"{names.show(names.max_angle, max_angle)} is below the finest normal tolerance, "
            f"0.1 degrees; use {names.show(names.max_angle, ANGLE_FLOOR)} or more"
        )
    demands = [_demand(s, max_angle is not None) for s in surfs]
    cap = min(max_triangles, memory_budget() // BYTES_PER_TRIANGLE)
    floor = tolerance_floor(surfs)
    if tol < floor:
        fit = max(floor, _tol_that_fits(demands, floor, max_angle, fractions, cap) or floor)
        raise EnvshadeError(
            f"{names.show(names.tol, tol)} is below {TOL_FLOOR:g} x the model's size "
            f"(bounding-box diagonal {model_size(surfs):.3g}), finer than rounding allows; "
            f"{names.tol}{names.sep}{_up(fit)} works"
        )
    est = _total(demands, tol, max_angle, fractions)
    if est > cap:
        hint = _what_fits(demands, tol, max_angle, fractions, cap, names)
        what = f"tessellating to {names.show(names.tol, tol)}" + (
            f" and {names.show(names.max_angle, max_angle)}" if max_angle is not None else ""
        )
        if est > max_triangles:
            raise EnvshadeError(
                f"{what} needs about {est:.3g} triangles, more than the budget of "
                f"{max_triangles:.3g} ({names.max_triangles}); {hint}"
            )
        room = _tol_that_fits(demands, tol, max_angle, fractions, cap)
        check_memory(
            float(est) * BYTES_PER_TRIANGLE,
            f"{what} (about {est:.3g} triangles)",
            option=names.tol if room is not None else None,
            largest=None if room is None else float(_up(room)),
        )
    return est


def _up(x: float) -> str:
    """x rounded up to 2 significant digits, as text."""
    e = math.floor(math.log10(x)) - 1
    return f"{math.ceil(x / 10.0**e) * 10.0**e:.2g}"


def _tol_that_fits(
    demands: Sequence[_Demand],
    tol: float,
    max_angle: float | None,
    fractions: Sequence[float] | None,
    cap: int,
) -> float | None:
    """The smallest tolerance >= ``tol`` whose estimate fits half of ``cap`` (the estimate is
    within 2x of the refiner's counts, so the value named does fit); None: none does."""
    cap = cap // 2
    lo, hi = math.log(tol), math.log(tol) + 60.0
    if _total(demands, tol, max_angle, fractions) <= cap:
        return tol
    if _total(demands, math.exp(hi), max_angle, fractions) > cap:
        return None
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        over = _total(demands, math.exp(mid), max_angle, fractions) > cap
        lo, hi = (mid, hi) if over else (lo, mid)
    return math.exp(hi)


def _what_fits(
    demands: Sequence[_Demand],
    tol: float,
    max_angle: float | None,
    fractions: Sequence[float] | None,
    cap: int,
    names: Names,
) -> str:
    """A tolerance (or normal tolerance) under which the estimate fits ``cap``."""
    fit = _tol_that_fits(demands, tol, max_angle, fractions, cap)
    if fit is not None:
        return f"{names.tol}{names.sep}{_up(fit)} fits"
    if max_angle is not None:
        a = max_angle
        while a < math.pi and _total(demands, tol, a, fractions) > cap // 2:
            a *= 1.25
        if a < math.pi:
            return f"{names.show(names.max_angle, a)} fits"
    need = 2 * _total(demands, tol, max_angle, fractions)
    return f"{names.max_triangles}{names.sep}{need} fits"
