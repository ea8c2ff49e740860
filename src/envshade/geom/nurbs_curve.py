"""NURBS curves: the shared control net, the per-segment power-basis fast path, NurbsCurve.

Piegl & Tiller A3.1-A3.2 / A4.1-A4.2 (points and derivatives), chapter 5 knot algorithms
through :mod:`.nurbs_knots`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import comb

from ..checks import as_array, as_float, as_int
from ..errors import EnvshadeError
from .nurbs_basis import (
    F64,
    _check_params,
    _rational_curve_ders,
    _ro,
    basis_funs,
    basis_matrix,
    ders_basis_funs,
    find_span,
    validate_knots,
)
from .nurbs_knots import (
    _decompose_rows,
    _split_rows,
    elevate_degree_rows,
    insert_knot_rows,
    refine_knots_rows,
    removal_tolerance,
    remove_knot_rows,
)

__all__ = ["NurbsCurve", "bernstein_to_power"]


# --------------------------------------------------------------------------------------------
# Fast path for many parameters: per-segment power basis (Bézier decomposition, then
# Bernstein -> monomial), a binned segment lookup, and Horner's rule per coordinate.
# --------------------------------------------------------------------------------------------
def bernstein_to_power(p: int) -> F64:
    """(p+1, p+1) matrix M with sum_i B_{i,p}(t) P_i = sum_k t^k (M @ P)_k."""
    m = np.zeros((p + 1, p + 1))
    for i in range(p + 1):
        for k in range(i, p + 1):
            m[k, i] = comb(p, i, exact=True) * comb(p - i, k - i, exact=True) * (-1) ** (k - i)
    return m


class _PowerTable:
    """Per-segment monomial coefficients of a curve's homogeneous (or polynomial) coordinates.

    coef[k][c] : (s,) coefficient of t^k for coordinate c on each segment, t = (u - a_s) / h_s
    in [0, 1]. Segments are found by binning the domain (bins of equal width, each mapped to
    the segment containing its start), then stepping over the few breakpoints inside a bin.
    """

    __slots__ = ("brk", "inv_h", "coef", "bins", "scale", "lut", "thr", "steps")

    def __init__(self, degree: int, knots: F64, pts: F64) -> None:
        brk, seg = _decompose_rows(degree, knots, pts)
        pw = np.einsum("ki,sid->skd", bernstein_to_power(degree), seg)  # (s, p+1, D)
        self.brk = brk
        self.inv_h = 1.0 / np.diff(brk)
        self.coef = [[np.ascontiguousarray(pw[:, k, c]) for c in range(pw.shape[2])]
                     for k in range(degree + 1)]  # fmt: skip
        n_seg = len(brk) - 1
        a, b = brk[0], brk[-1]
        # Bins narrower than half the smallest segment hold at most one breakpoint each, so
        # seg = lut[bin] + (u >= thr[bin]) is exact; very uneven knots cap the table size and
        # fall back to a few extra correction steps.
        gap = float(np.diff(brk).min())
        self.bins = int(min(1 << 18, max(64, 8 * n_seg, np.ceil(2.0 * (b - a) / gap))))
        self.scale = self.bins / (b - a)
        starts = a + np.arange(self.bins) / self.scale
        self.lut = np.clip(np.searchsorted(brk, starts, side="right") - 1, 0, n_seg - 1)
        inner = brk[1:-1]
        b_of = np.minimum(((inner - a) * self.scale).astype(np.intp), self.bins - 1)
        self.thr = np.full(self.bins, np.inf)
        counts = np.bincount(b_of, minlength=self.bins) if len(inner) else np.zeros(1, np.intp)
        one = counts[b_of] == 1 if len(inner) else np.zeros(0, bool)
        # A breakpoint alone in its bin: bins starting before it step over it by threshold.
        self.thr[b_of[one]] = inner[one]
        self.lut[b_of[one]] = np.searchsorted(brk, inner[one], side="left") - 1
        self.steps = int(counts.max()) if np.any(counts > 1) else 0

    def segments(self, u: F64) -> NDArray[np.intp]:
        b = ((u - self.brk[0]) * self.scale).astype(np.intp)
        np.minimum(b, self.bins - 1, out=b)
        seg = np.take(self.lut, b)
        seg += u >= np.take(self.thr, b)
        last = len(self.brk) - 2
        np.minimum(seg, last, out=seg)
        for _ in range(self.steps):  # only for bins holding several breakpoints
            nxt = np.take(self.brk, np.minimum(seg + 1, last + 1))
            seg += (u >= nxt) & (seg < last)
        return seg

    def evaluate(self, u: F64, out: F64) -> F64:
        """Values at u written into out (D, n): one row per coordinate.

        Works through the parameters in cache-sized chunks with preallocated buffers (the
        arithmetic is the same; fewer page faults and cache misses).
        """
        n = len(u)
        chunk = 1 << 15
        buf = np.empty(min(n, chunk))
        t = np.empty(min(n, chunk))
        for s in range(0, n, chunk):
            uc = u[s : s + chunk]
            m = len(uc)
            seg = self.segments(uc)
            tt, bb = t[:m], buf[:m]
            np.take(self.brk, seg, out=bb)
            np.subtract(uc, bb, out=tt)
            np.take(self.inv_h, seg, out=bb)
            tt *= bb
            for c in range(len(self.coef[0])):
                acc = out[c, s : s + m]
                np.take(self.coef[-1][c], seg, out=acc)
                for k in range(len(self.coef) - 2, -1, -1):
                    acc *= tt
                    np.take(self.coef[k][c], seg, out=bb)
                    acc += bb
        return out


# --------------------------------------------------------------------------------------------
# Curves
# --------------------------------------------------------------------------------------------
def _check_weights(w: ArrayLike | None, shape: tuple[int, ...], name: str = "weights") -> Any:
    if w is None:
        return None
    ww = np.asarray(w, dtype=np.float64)
    if ww.shape != shape:
        raise EnvshadeError(f"{name}: shape {ww.shape} does not match the control points {shape}")
    if not np.all(np.isfinite(ww)) or np.any(ww <= 0):
        bad = np.argwhere(~(np.isfinite(ww) & (ww > 0)))[0]
        at = ",".join(str(int(b)) for b in bad)
        raise EnvshadeError(f"{name}[{at}]={ww[tuple(bad)]:g}: weights must be positive")
    return ww


class _ControlNet:
    """The control net shared by curves and surfaces: control points (..., dim), weights
    (...) or None, and the homogeneous points (..., dim + 1) = (w P, w); all read-only."""

    __slots__ = ("_cp", "_w", "_pw")

    def _set_net(self, cp: F64, weights: ArrayLike | None) -> None:
        """Keep control points ``cp`` (..., dim) (finite) and their weights (checked)."""
        self._cp = _ro(cp)
        w = _check_weights(weights, cp.shape[:-1])
        self._w = None if w is None else _ro(w)
        ww = np.ones(cp.shape[:-1]) if w is None else w
        self._pw = _ro(np.concatenate([cp * ww[..., None], ww[..., None]], axis=-1))

    @property
    def control_points(self) -> F64:
        """(..., dim) Cartesian control points (read-only)."""
        return self._cp

    @property
    def weights(self) -> F64:
        """(...) weights (ones for a polynomial curve or surface)."""
        return self._w if self._w is not None else np.ones(self._cp.shape[:-1])

    @property
    def is_rational(self) -> bool:
        return self._w is not None

    @property
    def homogeneous(self) -> F64:
        """(..., dim + 1) homogeneous control points (w P, w)."""
        return self._pw

    @property
    def dim(self) -> int:
        return int(self._cp.shape[-1])

    def _moved_points(self, matrix: ArrayLike) -> F64:
        """The control points through a (dim+1, dim+1) affine or (dim, dim) linear matrix."""
        m = np.asarray(matrix, dtype=np.float64)
        d = self.dim
        return self._cp @ m[:d, :d].T + (m[:d, d] if m.shape == (d + 1, d + 1) else 0.0)


class NurbsCurve(_ControlNet):
    """An immutable NURBS curve C(u) = sum N_{i,p}(u) w_i P_i / sum N_{i,p}(u) w_i.

    degree : int >= 1;  knots : (n + p + 1,) full clamped knot vector;
    control_points : (n, dim) float;  weights : (n,) positive, or None (polynomial B-spline).
    """

    __slots__ = ("_p", "_u", "_pow")

    #: From this many parameters on, :meth:`evaluate` uses the cached per-segment power basis.
    POWER_PATH_MIN = 512

    def __init__(
        self,
        degree: int,
        knots: ArrayLike,
        control_points: ArrayLike,
        weights: ArrayLike | None = None,
    ) -> None:
        self._pow: _PowerTable | None = None
        cp = as_array("control_points", control_points)
        if cp.ndim != 2 or cp.shape[1] < 1:
            raise EnvshadeError(f"control_points: must be (n, dim), got shape {cp.shape}")
        self._p = as_int("degree", degree, lo=1)
        self._u = _ro(validate_knots(self._p, knots, len(cp)))
        self._set_net(cp, weights)

    @classmethod
    def from_homogeneous(
        cls, degree: int, knots: ArrayLike, pw: ArrayLike, rational: bool = True
    ) -> NurbsCurve:
        """From homogeneous control points (n, dim + 1) = (w P, w), weights last."""
        h = np.asarray(pw, dtype=np.float64)
        w = h[:, -1]
        if np.any(w <= 0):
            raise EnvshadeError("weights: homogeneous weights must be positive")
        return cls(degree, knots, h[:, :-1] / w[:, None], w if rational else None)

    # -- properties ----------------------------------------------------------------------
    @property
    def degree(self) -> int:
        return self._p

    @property
    def knots(self) -> F64:
        return self._u

    @property
    def n_control(self) -> int:
        return len(self._cp)

    @property
    def domain(self) -> tuple[float, float]:
        return float(self._u[self._p]), float(self._u[-self._p - 1])

    def _new(self, knots: F64, pw: F64, degree: int | None = None) -> NurbsCurve:
        return NurbsCurve.from_homogeneous(
            self._p if degree is None else degree, knots, pw, self.is_rational
        )

    # -- evaluation ---------------------------------------------------------------------
    def basis(self, u: ArrayLike, deriv: int = 0, sparse: bool = False) -> Any:
        """(n_params, n_control) basis matrix (see :func:`basis_matrix`)."""
        uu = _check_params(u, self._u, self._p)
        return basis_matrix(self._p, self._u, uu, deriv, sparse)

    def evaluate(self, u: ArrayLike) -> F64:
        """Points at parameters u (n,) -> (n, dim).

        Small arrays: A2.1 + A2.2 (vectorized Cox-de Boor) times the control points (A3.1 /
        A4.1). From ``POWER_PATH_MIN`` parameters on: the curve's Bézier segments converted
        once to monomial coefficients (cached), found by a binned lookup and evaluated by
        Horner's rule per coordinate; both agree to ~1e-15 relative.
        """
        uu = _check_params(u, self._u, self._p)
        if len(uu) >= self.POWER_PATH_MIN:
            if self._pow is None:
                src = self._cp if self._w is None else self._pw
                self._pow = _PowerTable(self._p, self._u, src)
            d1 = self._pw.shape[1] if self._w is not None else self.dim
            cols = self._pow.evaluate(uu, np.empty((d1, len(uu))))
            if self._w is not None:
                cols = cols[:-1] / cols[-1]
            return cols.T
        return self._evaluate_basis(uu)

    def _evaluate_basis(self, uu: F64) -> F64:
        p = self._p
        span = find_span(p, self._u, uu)
        nb = basis_funs(span, uu, p, self._u)
        base = span - p
        src = self._cp if self._w is None else self._pw
        out = nb[:, 0, None] * src[base]
        for j in range(1, p + 1):
            out += nb[:, j, None] * src[base + j]
        if self._w is None:
            return out
        return out[:, :-1] / out[:, -1:]

    def derivatives(self, u: ArrayLike, order: int = 1) -> F64:
        """Derivatives 0..order at u: (order + 1, n, dim) (A3.2 + A4.2 for rational curves)."""
        uu = _check_params(u, self._u, self._p)
        p = self._p
        span = find_span(p, self._u, uu)
        nd = ders_basis_funs(span, uu, p, order, self._u)  # (n, d+1, p+1)
        idx = span[:, None] - p + np.arange(p + 1)
        src = self._cp if self._w is None else self._pw
        a = np.einsum("nkj,njd->knd", nd, src[idx])
        if self._w is None:
            return a
        return _rational_curve_ders(a, order)

    def __call__(self, u: ArrayLike) -> F64:
        return self.evaluate(u)

    # -- knot algorithms ----------------------------------------------------------------
    def insert_knot(self, u: float, times: int = 1) -> NurbsCurve:
        """A5.1: the same curve with knot u inserted ``times`` times."""
        _check_params([u], self._u, self._p)
        kn, pw = insert_knot_rows(self._p, self._u, self._pw, float(u), times)
        return self._new(kn, pw)

    def refine(self, new_knots: ArrayLike) -> NurbsCurve:
        """A5.4: the same curve with all of ``new_knots`` inserted."""
        x = np.asarray(new_knots, dtype=np.float64).ravel()
        _check_params(x, self._u, self._p, "new_knots")
        kn, pw = refine_knots_rows(self._p, self._u, self._pw, x)
        return self._new(kn, pw)

    def remove_knot(self, u: float, times: int = 1, tol: float = 1e-9) -> tuple[NurbsCurve, int]:
        """A5.8: knot u removed up to ``times`` times while the curve moves at most ``tol``.

        ``tol`` is a Cartesian distance (converted to homogeneous space by eq. 5.30 for
        rational curves). Returns (curve, removed): the curve with ``removed`` fewer knots and
        control points (the same curve when removed == 0).
        """
        d = as_float("tol", tol, lo=0.0)
        k = as_int("times", times, lo=1)
        htol = removal_tolerance(d, self._pw, self.is_rational)
        kn, pw, removed = remove_knot_rows(self._p, self._u, self._pw, float(u), k, htol,
                                           self._pw.shape[1])  # fmt: skip
        return (self._new(kn, pw) if removed else self), removed

    def elevate(self, times: int = 1) -> NurbsCurve:
        """A5.9: the same curve with its degree raised by ``times``."""
        kn, pw = elevate_degree_rows(self._p, self._u, self._pw, int(times))
        return self._new(kn, pw, self._p + int(times))

    def bezier_segments(self) -> tuple[F64, F64]:
        """Bézier decomposition: (breakpoints (s + 1,), homogeneous segments (s, p + 1, dim + 1)).

        Segment k is the rational Bézier curve on [breakpoints[k], breakpoints[k + 1]].
        """
        return _decompose_rows(self._p, self._u, self._pw)

    def decompose(self) -> list[NurbsCurve]:
        """The Bézier pieces as NURBS curves (knots clamped on each piece's interval)."""
        brk, seg = self.bezier_segments()
        p = self._p
        return [
            self._new(np.r_[np.full(p + 1, brk[k]), np.full(p + 1, brk[k + 1])], seg[k])
            for k in range(len(seg))
        ]

    def reverse(self) -> NurbsCurve:
        """The same curve traversed backwards: C'(u) = C(a + b - u)."""
        kn = self._u[0] + self._u[-1] - self._u[::-1]
        return self._new(kn, self._pw[::-1])

    def split(self, u: float) -> tuple[NurbsCurve, NurbsCurve]:
        """Two curves on [a, u] and [u, b] (knot u inserted to full multiplicity)."""
        (kl, pl), (kr, pr) = _split_rows(self._p, self._u, self._pw, float(u))
        return self._new(kl, pl), self._new(kr, pr)

    def reparametrize(self, a: float = 0.0, b: float = 1.0) -> NurbsCurve:
        """The same curve with its domain mapped linearly onto [a, b]."""
        lo, hi = self._u[0], self._u[-1]
        kn = a + (self._u - lo) * ((b - a) / (hi - lo))
        kn[: self._p + 1], kn[-self._p - 1 :] = a, b
        return self._new(kn, self._pw)

    def transformed(self, matrix: ArrayLike) -> NurbsCurve:
        """Apply a (dim+1, dim+1) affine or (dim, dim) linear matrix to the control points."""
        return NurbsCurve(self._p, self._u, self._moved_points(matrix), self._w)

    def __repr__(self) -> str:
        kind = "rational" if self.is_rational else "polynomial"
        return (
            f"NurbsCurve(degree {self._p}, {self.n_control} {kind} control points, dim {self.dim})"
        )
