"""Bézier curves and tensor-product patches, evaluated as Bernstein basis matrices.

Evaluation of many parameters at once is ``B(t) @ P``: B is the (n, degree+1) matrix of
Bernstein polynomials (or their derivatives) and P the control points, so no Python loop runs
per point (Farin, "Curves and Surfaces for CAGD", ch. 4-5 and 14).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import comb

__all__ = ["bernstein_matrix", "bezier_curve", "bezier_patch_grid", "bezier_patch_points"]


def bernstein_matrix(degree: int, t: ArrayLike, deriv: int = 0) -> NDArray[np.float64]:
    """Bernstein basis (or its ``deriv``-th derivative) at parameters t: (n, degree + 1).

    B_{i,p}(t) = C(p, i) t^i (1 - t)^(p - i); the k-th derivative is
    p!/(p-k)! * sum_j (-1)^(k-j) C(k, j) B_{i-j, p-k}(t)  (Farin eq. 5.20).
    """
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    p = int(degree)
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
    c = np.asarray(control, dtype=np.float64)
    return bernstein_matrix(len(c) - 1, t, deriv) @ c


def bezier_patch_grid(
    control: ArrayLike, us: ArrayLike, vs: ArrayLike, du: int = 0, dv: int = 0
) -> NDArray[np.float64]:
    """Tensor-product patch on a parameter grid.

    control : (..., p+1, q+1, d) control nets (leading axes = many patches at once);
    us (nu,), vs (nv,)  ->  (..., nu, nv, d), the (du, dv) partial derivative of
    S(u, v) = sum_ij B_i(u) B_j(v) P_ij; the first control index runs with u.
    """
    c = np.asarray(control, dtype=np.float64)
    bu = bernstein_matrix(c.shape[-3] - 1, us, du)
    bv = bernstein_matrix(c.shape[-2] - 1, vs, dv)
    return np.einsum("ai,...ijd,bj->...abd", bu, c, bv, optimize=True)


def bezier_patch_points(
    control: ArrayLike, u: ArrayLike, v: ArrayLike, du: int = 0, dv: int = 0
) -> NDArray[np.float64]:
    """One patch at paired parameters: control (p+1, q+1, d), u, v (n,) -> (n, d)."""
    c = np.asarray(control, dtype=np.float64)
    bu = bernstein_matrix(c.shape[0] - 1, u, du)
    bv = bernstein_matrix(c.shape[1] - 1, v, dv)
    return np.einsum("ni,ijd,nj->nd", bu, c, bv, optimize=True)
