"""Bézier curves and tensor-product patches, evaluated as Bernstein basis matrices.

Evaluation of many parameters at once is ``B(t) @ P``: B is the (n, degree+1) matrix of
Bernstein polynomials (or their derivatives) and P the control points, so no Python loop runs
per point (Farin, "Curves and Surfaces for CAGD", ch. 4-5 and 14).

Rational curves and patches use homogeneous control points (w P, w), weights last: the same
matrix products give the homogeneous curve, then one division (and the quotient rule for
derivatives). De Casteljau subdivision and degree elevation act on control polygons of any
dimension, homogeneous ones included; ``circular_arc_bezier`` is the exact rational
quadratic arc (middle weight cos(theta / 2)).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import comb

from ..checks import as_array, as_int
from ..errors import EnvshadeError

__all__ = [
    "bernstein_matrix",
    "bezier_curve",
    "bezier_patch_grid",
    "bezier_patch_points",
    "bezier_elevate",
    "circular_arc_bezier",
    "de_casteljau",
    "from_homogeneous",
    "rational_bezier_curve",
    "rational_bezier_patch_grid",
    "rational_derivatives_from_homogeneous",
    "to_homogeneous",
]


def bernstein_matrix(degree: int, t: ArrayLike, deriv: int = 0) -> NDArray[np.float64]:
    """Bernstein basis (or its ``deriv``-th derivative) at parameters t: (n, degree + 1).

    B_{i,p}(t) = C(p, i) t^i (1 - t)^(p - i); the k-th derivative is
    p!/(p-k)! * sum_j (-1)^(k-j) C(k, j) B_{i-j, p-k}(t)  (Farin eq. 5.20).
    """
    t = np.atleast_1d(as_array("t", t))
    p = as_int("degree", degree, lo=0)
    deriv = as_int("deriv", deriv, lo=0)
    if deriv > p:
        return np.zeros((t.size, p + 1))
    q = p - deriv
    i = np.arange(q + 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        low = comb(q, i) * np.power(t[:, None], i) * np.power(1.0 - t[:, None], q - i)
    if deriv == 0:
        return low
    out = np.zeros((t.size, p + 1))
    scale = np.prod(np.arange(p - deriv + 1, p + 1, dtype=np.float64))
    for j in range(deriv + 1):  # deriv + 1 shifted copies; vectorized over t
        out[:, j : j + q + 1] += (-1) ** (deriv - j) * comb(deriv, j) * low
    return scale * out


def bezier_curve(control: ArrayLike, t: ArrayLike, deriv: int = 0) -> NDArray[np.float64]:
    """Points (or derivatives) of a polynomial Bézier curve: control (p+1, d), t (n,) -> (n, d)."""
    c = as_array("control", control)
    if c.ndim not in (1, 2) or len(c) < 1:
        raise EnvshadeError(f"control must have shape (p+1, d), got {c.shape}")
    return bernstein_matrix(len(c) - 1, t, deriv) @ c


def bezier_patch_grid(
    control: ArrayLike, us: ArrayLike, vs: ArrayLike, du: int = 0, dv: int = 0
) -> NDArray[np.float64]:
    """Tensor-product patch on a parameter grid.

    control : (..., p+1, q+1, d) control nets (leading axes = many patches at once);
    us (nu,), vs (nv,)  ->  (..., nu, nv, d), the (du, dv) partial derivative of
    S(u, v) = sum_ij B_i(u) B_j(v) P_ij; the first control index runs with u.
    """
    c = as_array("control", control)
    if c.ndim < 3 or 0 in c.shape[-3:-1]:
        raise EnvshadeError(f"control must have shape (..., p+1, q+1, d), got {c.shape}")
    bu = bernstein_matrix(c.shape[-3] - 1, us, du)
    bv = bernstein_matrix(c.shape[-2] - 1, vs, dv)
    return np.einsum("ai,...ijd,bj->...abd", bu, c, bv, optimize=True)


def bezier_patch_points(
    control: ArrayLike, u: ArrayLike, v: ArrayLike, du: int = 0, dv: int = 0
) -> NDArray[np.float64]:
    """One patch at paired parameters: control (p+1, q+1, d), u, v (n,) -> (n, d)."""
    c = as_array("control", control)
    if c.ndim != 3 or 0 in c.shape[:2]:
        raise EnvshadeError(f"control must have shape (p+1, q+1, d), got {c.shape}")
    bu = bernstein_matrix(c.shape[0] - 1, u, du)
    bv = bernstein_matrix(c.shape[1] - 1, v, dv)
    return np.einsum("ni,ijd,nj->nd", bu, c, bv, optimize=True)


# --------------------------------------------------------------------------------------------
# Rational Bézier (homogeneous control points, weights last), subdivision, exact arcs
# --------------------------------------------------------------------------------------------
def to_homogeneous(points: ArrayLike, weights: ArrayLike | None = None) -> NDArray[np.float64]:
    """Cartesian points (..., d) and weights (...) -> homogeneous (..., d + 1) = (w P, w)."""
    p = np.asarray(points, dtype=np.float64)
    w = np.ones(p.shape[:-1]) if weights is None else np.asarray(weights, dtype=np.float64)
    return np.concatenate([p * w[..., None], w[..., None]], axis=-1)


def from_homogeneous(pw: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous points (..., d + 1) -> Cartesian (..., d) (divide by the last coordinate)."""
    h = np.asarray(pw, dtype=np.float64)
    return h[..., :-1] / h[..., -1:]


def rational_derivatives_from_homogeneous(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Derivatives of C = A / w from those of the homogeneous curve (Piegl & Tiller eq. 4.8).

    a : (k+1, ..., d+1) derivatives 0..k of (w C, w)  ->  (k+1, ..., d) derivatives of C.
    """
    num, w = a[..., :-1], a[..., -1:]
    out = np.empty_like(num)
    for k in range(len(a)):
        v = num[k].copy()
        for i in range(1, k + 1):
            v -= comb(k, i) * w[i] * out[k - i]
        out[k] = v / w[0]
    return out


def rational_bezier_curve(
    control_w: ArrayLike, t: ArrayLike, deriv: int = 0
) -> NDArray[np.float64]:
    """Rational Bézier curve (or its deriv-th derivative) from homogeneous control points.

    control_w : (p+1, d+1) = (w_i P_i, w_i);  t : (n,)  ->  (n, d). The homogeneous curve is
    the Bernstein matrix times the control points; the quotient rule is applied for derivatives.
    """
    c = np.asarray(control_w, dtype=np.float64)
    p = len(c) - 1
    a = np.stack([bernstein_matrix(p, t, k) @ c for k in range(deriv + 1)])
    return rational_derivatives_from_homogeneous(a)[deriv]


def rational_bezier_patch_grid(
    control_w: ArrayLike, us: ArrayLike, vs: ArrayLike
) -> NDArray[np.float64]:
    """Rational tensor-product patches on a grid: (..., p+1, q+1, d+1) -> (..., nu, nv, d)."""
    return from_homogeneous(bezier_patch_grid(control_w, us, vs))


def de_casteljau(control: ArrayLike, t: float, axis: int = -2) -> tuple[NDArray, NDArray]:
    """Split Bézier control polygons at t by de Casteljau's algorithm (Farin ch. 4).

    control : (..., p+1, ..., d) with the control index on ``axis`` (default: the second-last,
    so (p+1, d) curves, many curves (m, p+1, d), or a patch's u direction with axis=-3).
    Works unchanged on homogeneous points (rational curves). Returns (left, right), each the
    same shape: the pieces on [0, t] and [t, 1].
    """
    c = np.moveaxis(np.asarray(control, dtype=np.float64), axis, 0)
    p = c.shape[0] - 1
    left = [c[0]]
    right = [c[p]]
    cur = c
    for _ in range(p):  # p levels of the triangle, each over all polygons at once
        cur = (1.0 - t) * cur[:-1] + t * cur[1:]
        left.append(cur[0])
        right.append(cur[-1])
    lft = np.moveaxis(np.stack(left), 0, axis)
    rgt = np.moveaxis(np.stack(right[::-1]), 0, axis)
    return lft, rgt


def bezier_elevate(control: ArrayLike, times: int = 1, axis: int = -2) -> NDArray[np.float64]:
    """Degree elevation of Bézier control polygons: Q_i = i/(p+1) P_{i-1} + (1 - i/(p+1)) P_i."""
    c = np.moveaxis(np.asarray(control, dtype=np.float64), axis, 0)
    for _ in range(int(times)):
        p = c.shape[0] - 1
        a = (np.arange(1, p + 1) / (p + 1)).reshape((-1,) + (1,) * (c.ndim - 1))
        mid = a * c[:-1] + (1.0 - a) * c[1:]
        c = np.concatenate([c[:1], mid, c[-1:]])
    return np.moveaxis(c, 0, axis)


def circular_arc_bezier(
    theta: float, radius: float = 1.0, start: float = 0.0
) -> NDArray[np.float64]:
    """Exact circular arc of angle theta (0 < theta < pi) as a rational quadratic Bézier.

    Returns homogeneous control points (3, 3) in the xy plane, centred at the origin, from
    angle ``start`` to ``start + theta``: P0, P2 on the circle, P1 at the tangents' crossing
    (distance r / cos(theta/2)), weights (1, cos(theta / 2), 1) (Farin ch. 13; Piegl & Tiller
    section 7.3).
    """
    if not 0.0 < theta < np.pi:
        raise ValueError(f"arc angle {theta} must lie in (0, pi)")
    h = 0.5 * theta
    w1 = np.cos(h)
    a = np.array([start, start + h, start + theta])
    r = np.array([radius, radius / w1, radius])
    pts = np.stack([r * np.cos(a), r * np.sin(a)], -1)
    return to_homogeneous(pts, np.array([1.0, w1, 1.0]))
