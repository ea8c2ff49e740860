"""Fitting NURBS curves and surfaces to points (Piegl & Tiller, "The NURBS Book", chapter 9).

* :func:`parameters` : chord length (eqs. 9.4-9.5), centripetal (eq. 9.6) or uniform ū_k.
* :func:`interpolate_curve` : global interpolation (A9.1) on averaging knots (eq. 9.8), with
  optional end derivatives (section 9.2.2, eqs. 9.11-9.22; the cubic case is A9.2's system).
* :func:`approximate_curve` : least squares with fixed end points and a fixed number of control
  points (A9.7, eqs. 9.63-9.67, knots by eqs. 9.68-9.69).
* :func:`interpolate_surface` : global interpolation of a grid (A9.3 parameters, A9.4).
* :func:`approximate_surface` : least squares on a grid (section 9.4.3: u rows, then v).
* :func:`fit_curve` : the fewest control points (searched) whose least-squares curve meets a
  tolerance at the data points.

Every system is banded (p + 1 non-zeros per row): it is built as a scipy.sparse matrix and
solved with LAPACK's banded solvers (scipy.linalg.solve_banded / solveh_banded), all
coordinates (and, for surfaces, all rows of the grid) as right-hand sides of one solve, so
10^5 points take milliseconds. Results are polynomial (non-rational) curves and surfaces.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import LinAlgError, solve_banded, solveh_banded
from scipy.sparse import csr_matrix, vstack

from ..checks import as_array, as_float, as_int
from ..errors import EnvshadeError
from .nurbs_basis import F64, basis_matrix
from .nurbs_curve import NurbsCurve
from .nurbs_surface import NurbsSurface

__all__ = [
    "PARAMETRIZATIONS",
    "approximate_curve",
    "approximate_surface",
    "approximation_knots",
    "averaging_knots",
    "fit_curve",
    "interpolate_curve",
    "interpolate_surface",
    "parameters",
]

PARAMETRIZATIONS = ("chord", "centripetal", "uniform")


# --------------------------------------------------------------------------------------------
# Checks, parameters and knots
# --------------------------------------------------------------------------------------------
def _check_points(points: ArrayLike, degree: int, name: str = "points") -> F64:
    """(n, dim) finite points, at least degree + 1, no two consecutive ones equal."""
    q = as_array(name, points)
    if q.ndim != 2 or q.shape[1] < 1:
        raise EnvshadeError(f"{name} must have shape (n, dim), got {q.shape}")
    if len(q) < degree + 1:
        raise EnvshadeError(
            f"{name}: degree {degree} needs at least {degree + 1} points, got {len(q)}"
        )
    same = np.flatnonzero(np.all(q[1:] == q[:-1], axis=1))
    if same.size:
        i = int(same[0])
        raise EnvshadeError(
            f"{name}: {same.size} repeated consecutive point(s) (first: {name}[{i}] == "
            f"{name}[{i + 1}]); remove duplicates before fitting"
        )
    return q


def _kind(kind: str) -> str:
    if kind not in PARAMETRIZATIONS:
        raise EnvshadeError(
            f"parametrization must be one of {', '.join(PARAMETRIZATIONS)}, got {kind!r}"
        )
    return kind


def _chord_params(q: NDArray[Any], kind: str) -> tuple[F64, F64]:
    """ū along axis 0 of q (n, ..., dim) for every trailing column; returns (ū (n, ...), total)."""
    n = q.shape[0]
    if kind == "uniform":
        u = np.broadcast_to(np.linspace(0.0, 1.0, n).reshape((n,) + (1,) * (q.ndim - 2)),
                            (n,) + q.shape[1:-1])  # fmt: skip
        return np.array(u), np.ones(q.shape[1:-1])
    d = np.linalg.norm(np.diff(q, axis=0), axis=-1)
    if kind == "centripetal":
        d = np.sqrt(d)
    c = np.concatenate([np.zeros((1,) + d.shape[1:]), np.cumsum(d, axis=0)])
    total = c[-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = c / total
    u[-1] = 1.0
    return u, total


def parameters(points: ArrayLike, kind: str = "chord") -> F64:
    """Parameters ū_k in [0, 1] for points (n, dim): (n,), ū_0 = 0, ū_{n-1} = 1.

    ``kind``: "chord" (eq. 9.5, proportional to chord lengths), "centripetal" (eq. 9.6, to
    their square roots) or "uniform" (equally spaced).
    """
    q = _check_points(points, 1)
    return _chord_params(q, _kind(kind))[0]


def averaging_knots(params: ArrayLike, degree: int) -> F64:
    """Knots by averaging (eq. 9.8): u_{j+p} = (ū_j + ... + ū_{j+p-1}) / p, j = 1..n-p; (n+p+1,)."""
    u = np.asarray(params, dtype=np.float64)
    p = int(degree)
    inner = np.lib.stride_tricks.sliding_window_view(u[1:-1], p).mean(axis=1) if p > 0 else u
    return np.r_[np.full(p + 1, u[0]), inner, np.full(p + 1, u[-1])]


def approximation_knots(params: ArrayLike, degree: int, n_control: int) -> F64:
    """Knots for least squares (eqs. 9.68-9.69): every knot span holds some ū_k; (n_control+p+1,).

    d = n_params / (n_control - p); u_{p+j} = (1 - a) ū_{i-1} + a ū_i with i = int(j d),
    a = j d - i, j = 1..n_control-p-1.
    """
    u = np.asarray(params, dtype=np.float64)
    p, n = int(degree), int(n_control)
    d = len(u) / (n - p)
    jd = np.arange(1, n - p) * d
    i = jd.astype(np.intp)
    a = jd - i
    inner = (1.0 - a) * u[i - 1] + a * u[np.minimum(i, len(u) - 1)]
    return np.r_[np.full(p + 1, u[0]), inner, np.full(p + 1, u[-1])]


# --------------------------------------------------------------------------------------------
# Banded solves
# --------------------------------------------------------------------------------------------
def _solve_sparse_banded(a: Any, rhs: F64) -> F64:
    """Solve the square sparse system a x = rhs (rhs (n, k)) by LAPACK's banded LU (gbsv)."""
    coo = a.tocoo()
    off = coo.row - coo.col
    lo, up = max(int(off.max()), 0), max(int(-off.min()), 0)
    ab = np.zeros((lo + up + 1, a.shape[1]))
    ab[up + off, coo.col] = coo.data
    return np.asarray(solve_banded((lo, up), ab, rhs, check_finite=False))


def _solve_spd_banded(a: Any, rhs: F64, band: int) -> F64:
    """Solve a symmetric positive definite sparse system with bandwidth ``band`` (pbsv).

    Cholesky refuses a nearly singular matrix (a basis function that barely reaches any data
    parameter, as in very uneven point spacing); the banded LU with pivoting then solves it.
    """
    coo = a.tocoo()
    keep = coo.row <= coo.col
    ab = np.zeros((band + 1, a.shape[1]))
    ab[band + coo.row[keep] - coo.col[keep], coo.col[keep]] = coo.data[keep]
    try:
        return np.asarray(solveh_banded(ab, rhs, check_finite=False))
    except LinAlgError:
        try:
            return _solve_sparse_banded(a, rhs)
        except LinAlgError:
            raise EnvshadeError(
                "least squares: the system is singular (a control point influences no data "
                "point); use fewer control points"
            ) from None


def _interp_rows(
    u: F64, knots: F64, p: int, q: F64, d0: F64 | None = None, d1: F64 | None = None
) -> F64:
    """Control rows (n_ctrl, D) of the degree-p spline on ``knots`` through q (n, D) at u (n,).

    With end derivatives d0 / d1 (D,), their rows N'(ū_0) P = d0 and N'(ū_n) P = d1 sit next to
    the end point rows, which keeps the matrix banded.
    """
    a = basis_matrix(p, knots, u, sparse=True)
    if d0 is None and d1 is None:
        return _solve_sparse_banded(a, q)
    blocks: list[Any] = [a[:1]]
    rhs = [q[:1]]
    if d0 is not None:
        blocks.append(csr_matrix(basis_matrix(p, knots, u[:1], 1, sparse=True)))
        rhs.append(d0[None])
    blocks.append(a[1:-1])
    rhs.append(q[1:-1])
    if d1 is not None:
        blocks.append(csr_matrix(basis_matrix(p, knots, u[-1:], 1, sparse=True)))
        rhs.append(d1[None])
    blocks += [a[-1:]]
    rhs.append(q[-1:])
    return _solve_sparse_banded(vstack(blocks, format="csr"), np.concatenate(rhs))


def _lsq_rows(u: F64, knots: F64, p: int, n_ctrl: int, q: F64) -> F64:
    """A9.7 for many columns: q (m, D) at u (m,) -> control rows (n_ctrl, D), ends fixed."""
    out = np.empty((n_ctrl, q.shape[1]))
    out[0], out[-1] = q[0], q[-1]
    if n_ctrl <= 2:
        return out
    full = basis_matrix(p, knots, u[1:-1], sparse=True).tocsc()
    ends = full[:, [0, n_ctrl - 1]]
    rk = q[1:-1] - ends @ q[[0, -1]]  # eq. 9.63
    n_mat = full[:, 1 : n_ctrl - 1]
    ntn = (n_mat.T @ n_mat).tocsr()  # banded, bandwidth p, symmetric positive definite
    r = n_mat.T @ rk  # eq. 9.67
    out[1:-1] = _solve_spd_banded(ntn, r, p)
    return out


# --------------------------------------------------------------------------------------------
# Curves
# --------------------------------------------------------------------------------------------
def _vector(name: str, value: ArrayLike | None, dim: int) -> F64 | None:
    if value is None:
        return None
    return as_array(name, value, shape=(dim,))


def interpolate_curve(
    points: ArrayLike,
    degree: int = 3,
    parametrization: str = "chord",
    *,
    start_derivative: ArrayLike | None = None,
    end_derivative: ArrayLike | None = None,
) -> NurbsCurve:
    """The degree-p B-spline through every point (A9.1), domain [0, 1].

    points : (n, dim), n >= degree + 1, no two consecutive ones equal. Parameters by
    :func:`parameters`; knots by averaging (eq. 9.8). ``start_derivative`` / ``end_derivative``
    (dim,): C'(0) and C'(1) with respect to the curve parameter on [0, 1] (a unit tangent times
    the total chord length is the natural speed); each adds one control point, and the knots
    average the parameter list with that end parameter doubled (eq. 9.22 when both are given).
    Returns a curve with n (+1 per derivative) control points.
    """
    p = as_int("degree", degree, lo=1)
    q = _check_points(points, p)
    u, _ = _chord_params(q, _kind(parametrization))
    d0 = _vector("start_derivative", start_derivative, q.shape[1])
    d1 = _vector("end_derivative", end_derivative, q.shape[1])
    ext = np.r_[u[:1] if d0 is not None else [], u, u[-1:] if d1 is not None else []]
    knots = averaging_knots(ext, p)
    return NurbsCurve(p, knots, _interp_rows(u, knots, p, q, d0, d1))


def _check_n_control(name: str, value: int, p: int, n_points: int) -> int:
    return as_int(name, value, lo=max(p + 1, 2), hi=n_points)


def approximate_curve(
    points: ArrayLike, degree: int = 3, n_control: int = 10, parametrization: str = "chord"
) -> NurbsCurve:
    """Least-squares B-spline with ``n_control`` control points (A9.7), domain [0, 1].

    points : (m, dim); the curve passes through the first and last point and minimises the sum
    of squared distances sum_k |C(ū_k) - Q_k|^2 over the others (ū_k by :func:`parameters`,
    knots by :func:`approximation_knots`). degree + 1 <= n_control <= m.
    """
    p = as_int("degree", degree, lo=1)
    q = _check_points(points, p)
    n = _check_n_control("n_control", n_control, p, len(q))
    u, _ = _chord_params(q, _kind(parametrization))
    knots = approximation_knots(u, p, n)
    return NurbsCurve(p, knots, _lsq_rows(u, knots, p, n, q))


def fit_curve(
    points: ArrayLike, degree: int = 3, tol: float = 1e-3, parametrization: str = "chord"
) -> NurbsCurve:
    """The least-squares curve (:func:`approximate_curve`) with the fewest control points found
    whose error max_k |C(ū_k) - Q_k| (an upper bound of each point's distance to the curve, in
    the points' units) is at most ``tol``.

    The number of control points grows geometrically (x1.5) until the tolerance is met, then a
    bisection narrows it down; with as many control points as points the curve interpolates, so
    a fit always exists. Cost: O(log m) banded least-squares solves of m points.
    """
    p = as_int("degree", degree, lo=1)
    q = _check_points(points, p)
    t = as_float("tol", tol, lo=0.0, lo_open=True)
    kind = _kind(parametrization)
    u, _ = _chord_params(q, kind)
    m = len(q)
    lo_n = max(p + 1, 2)

    def attempt(n: int) -> tuple[float, NurbsCurve | None]:
        if n >= m:
            c = NurbsCurve(p, averaging_knots(u, p), _interp_rows(u, averaging_knots(u, p), p, q))
        else:
            kn = approximation_knots(u, p, n)
            try:
                c = NurbsCurve(p, kn, _lsq_rows(u, kn, p, n, q))
            except EnvshadeError:  # singular for this count: counts as not meeting tol
                return np.inf, None
        err = np.linalg.norm(basis_matrix(p, c.knots, u, sparse=True) @ c.control_points - q,
                             axis=1)  # fmt: skip
        return float(err.max()), c

    bad, n = lo_n - 1, lo_n
    err, best = attempt(n)
    while err > t and n < m:
        bad, n = n, min(m, max(n + 1, int(n * 1.5)))
        err, best = attempt(n)
    good = n
    while good - bad > 1:  # bisection between a failing and a passing count
        mid = (good + bad) // 2
        e, c = attempt(mid)
        if e <= t:
            good, best = mid, c
        else:
            bad = mid
    assert best is not None  # the interpolating count always succeeds
    return best


# --------------------------------------------------------------------------------------------
# Surfaces (grids of points (nu, nv, dim), the first index running with u)
# --------------------------------------------------------------------------------------------
def _check_grid(points: ArrayLike, p: int, q: int) -> F64:
    g = as_array("points", points)
    if g.ndim != 3 or g.shape[2] < 1:
        raise EnvshadeError(f"points must be a grid of shape (nu, nv, dim), got {g.shape}")
    if g.shape[0] < p + 1 or g.shape[1] < q + 1:
        raise EnvshadeError(
            f"points: degrees {p} x {q} need at least {p + 1} x {q + 1} points, got "
            f"{g.shape[0]} x {g.shape[1]}"
        )
    return g


def _grid_params(g: F64, kind: str) -> tuple[F64, F64]:
    """A9.3 (SurfMeshParams): ū (nu,) and v̄ (nv,), each the mean over the grid's rows of the
    rows' parameters; rows of zero length (a collapsed edge) are left out of the mean."""
    out = []
    for grid in (g, g.transpose(1, 0, 2)):
        u, total = _chord_params(grid, kind)
        ok = total > 0
        if not np.any(ok):
            raise EnvshadeError("points: every row of the grid has zero length")
        if np.any(np.diff(u[:, ok], axis=0) <= 0):
            raise EnvshadeError("points: the grid has repeated consecutive points in a row")
        mean = u[:, ok].mean(axis=1)
        mean[0], mean[-1] = 0.0, 1.0
        out.append(mean)
    return out[0], out[1]


def interpolate_surface(
    points: ArrayLike, degree_u: int = 3, degree_v: int = 3, parametrization: str = "chord"
) -> NurbsSurface:
    """The degree (p, q) B-spline surface through a grid of points (A9.4), domain [0, 1]^2.

    points : (nu, nv, dim). Parameters by A9.3, knots by averaging in each direction; curves are
    interpolated through the u columns (all in one banded solve), then through the v rows of the
    result. Returns a surface with (nu, nv) control points.
    """
    p = as_int("degree_u", degree_u, lo=1)
    q = as_int("degree_v", degree_v, lo=1)
    g = _check_grid(points, p, q)
    nu, nv, dim = g.shape
    u, v = _grid_params(g, _kind(parametrization))
    ku, kv = averaging_knots(u, p), averaging_knots(v, q)
    r = _interp_rows(u, ku, p, g.reshape(nu, -1)).reshape(nu, nv, dim)
    rt = r.transpose(1, 0, 2).reshape(nv, -1)
    cp = _interp_rows(v, kv, q, rt).reshape(nv, nu, dim).transpose(1, 0, 2)
    return NurbsSurface(p, q, ku, kv, cp)


def approximate_surface(
    points: ArrayLike,
    degree_u: int = 3,
    degree_v: int = 3,
    n_control_u: int = 10,
    n_control_v: int = 10,
    parametrization: str = "chord",
) -> NurbsSurface:
    """Least-squares surface with (n_control_u, n_control_v) control points (section 9.4.3).

    points : (nu, nv, dim). A9.7 through every u column (ends fixed), then through every v row
    of the intermediate control points; parameters by A9.3, knots by eqs. 9.68-9.69.
    """
    p = as_int("degree_u", degree_u, lo=1)
    q = as_int("degree_v", degree_v, lo=1)
    g = _check_grid(points, p, q)
    nu, nv, dim = g.shape
    cu = _check_n_control("n_control_u", n_control_u, p, nu)
    cv = _check_n_control("n_control_v", n_control_v, q, nv)
    u, v = _grid_params(g, _kind(parametrization))
    ku, kv = approximation_knots(u, p, cu), approximation_knots(v, q, cv)
    r = _lsq_rows(u, ku, p, cu, g.reshape(nu, -1)).reshape(cu, nv, dim)
    rt = r.transpose(1, 0, 2).reshape(nv, -1)
    cp = _lsq_rows(v, kv, q, cv, rt).reshape(cv, cu, dim).transpose(1, 0, 2)
    return NurbsSurface(p, q, ku, kv, cp)
