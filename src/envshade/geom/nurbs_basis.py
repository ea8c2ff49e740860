"""NURBS basis functions and parameter checks (Piegl & Tiller, "The NURBS Book", chapter 2).

A2.1 FindSpan, A2.2 BasisFuns, A2.3 DersBasisFuns, the banded basis matrix, knot vector
validation and the rational-derivative quotient rules A4.2 / A4.4. Every function takes an
array of parameters: the book's loops run over the degree, the arithmetic over all parameters.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import comb

from ..checks import as_array, as_int
from ..errors import EnvshadeError

__all__ = [
    "F64",
    "find_span",
    "basis_funs",
    "ders_basis_funs",
    "basis_matrix",
    "validate_knots",
]

F64 = NDArray[np.float64]


def _ro(a: NDArray[Any]) -> NDArray[Any]:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


def validate_knots(degree: int, knots: ArrayLike, n_ctrl: int, name: str = "knots") -> F64:
    """Check a full clamped knot vector; returns it as float64 (m,) with m = n_ctrl + degree + 1.

    Raises EnvshadeError naming ``name`` when the length, monotonicity, clamping or an interior
    multiplicity above the degree is wrong.
    """
    p = as_int("degree", degree, lo=1)
    u = as_array(name, knots, finite=False)
    if u.ndim != 1:
        raise EnvshadeError(f"{name}: must be a flat list of numbers")
    if n_ctrl < p + 1:
        raise EnvshadeError(
            f"control_points: degree {p} needs at least {p + 1} control points, got {n_ctrl}"
        )
    if len(u) != n_ctrl + p + 1:
        raise EnvshadeError(
            f"{name}: length {len(u)} != number of control points + degree + 1 = {n_ctrl + p + 1}"
        )
    if not np.all(np.isfinite(u)):
        raise EnvshadeError(f"{name}: must be finite numbers")
    d = np.diff(u)
    if np.any(d < 0):
        i = int(np.argmax(d < 0))
        raise EnvshadeError(
            f"{name}: must be non-decreasing ({name}[{i}]={u[i]:g} > {name}[{i + 1}]={u[i + 1]:g})"
        )
    if np.any(u[: p + 1] != u[0]) or np.any(u[-p - 1 :] != u[-1]):
        raise EnvshadeError(f"{name}: must be clamped (first and last {p + 1} knots equal)")
    if u[-1] <= u[0]:
        raise EnvshadeError(f"{name}: the domain is empty ({name}[0] == {name}[-1])")
    _, counts = np.unique(u[p + 1 : -p - 1], return_counts=True)
    if counts.size and counts.max() > p:
        raise EnvshadeError(f"{name}: an interior knot has multiplicity > degree {p}")
    return u


def find_span(degree: int, knots: F64, u: ArrayLike) -> NDArray[np.intp]:
    """A2.1 FindSpan for many parameters: span index i with U_i <= u < U_{i+1}, (n,) int.

    Vectorized with a binary search (np.searchsorted); u = U_m (the end) maps to the last
    non-empty span, as in the book.
    """
    u = np.asarray(u, dtype=np.float64)
    n = len(knots) - degree - 2
    s = np.searchsorted(knots, u, side="right") - 1
    return np.clip(s, degree, n)


def basis_funs(span: NDArray[np.intp], u: F64, degree: int, knots: F64) -> F64:
    """A2.2 BasisFuns: the p + 1 non-zero basis functions N_{span-p..span, p}(u), (n, p+1).

    The Cox-de Boor triangle runs over the degree (p (p+1) / 2 steps); each step is an array
    operation over all n parameters.
    """
    p = degree
    left = [np.zeros(0)] + [u - knots[span + 1 - j] for j in range(1, p + 1)]
    right = [np.zeros(0)] + [knots[span + j] - u for j in range(1, p + 1)]
    n_: list[F64] = [np.ones_like(u)]
    for j in range(1, p + 1):
        saved = np.zeros_like(u)
        new: list[F64] = []
        for r in range(j):
            temp = n_[r] / (right[r + 1] + left[j - r])
            new.append(saved + right[r + 1] * temp)
            saved = left[j - r] * temp
        new.append(saved)
        n_ = new
    return np.stack(n_, axis=-1)


def ders_basis_funs(span: NDArray[np.intp], u: F64, degree: int, n_ders: int, knots: F64) -> F64:
    """A2.3 DersBasisFuns: derivatives 0..n_ders of the non-zero basis functions.

    Returns (n, n_ders + 1, p + 1): entry [:, k, j] is the k-th derivative of N_{span-p+j, p}.
    Orders above the degree are zero.
    """
    p = degree
    m = u.shape[0]
    nd = min(n_ders, p)
    ndu = [[np.zeros(m) for _ in range(p + 1)] for _ in range(p + 1)]
    ndu[0][0] = np.ones(m)
    left = [np.zeros(0)] + [u - knots[span + 1 - j] for j in range(1, p + 1)]
    right = [np.zeros(0)] + [knots[span + j] - u for j in range(1, p + 1)]
    for j in range(1, p + 1):
        saved = np.zeros(m)
        for r in range(j):
            ndu[j][r] = right[r + 1] + left[j - r]  # knot differences (lower triangle)
            temp = ndu[r][j - 1] / ndu[j][r]
            ndu[r][j] = saved + right[r + 1] * temp  # basis functions (upper triangle)
            saved = left[j - r] * temp
        ndu[j][j] = saved
    ders = np.zeros((m, n_ders + 1, p + 1))
    for j in range(p + 1):
        ders[:, 0, j] = ndu[j][p]
    for r in range(p + 1):
        a = [[np.zeros(m) for _ in range(p + 1)] for _ in range(2)]
        s1, s2 = 0, 1
        a[0][0] = np.ones(m)
        for k in range(1, nd + 1):
            d = np.zeros(m)
            rk, pk = r - k, p - k
            if r >= k:
                a[s2][0] = a[s1][0] / ndu[pk + 1][rk]
                d = a[s2][0] * ndu[rk][pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][rk + j]
                d = d + a[s2][j] * ndu[rk + j][pk]
            if r <= pk:
                a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r]
                d = d + a[s2][k] * ndu[r][pk]
            ders[:, k, r] = d
            s1, s2 = s2, s1
    fac = float(p)
    for k in range(1, nd + 1):
        ders[:, k, :] *= fac
        fac *= p - k
    return ders


def basis_matrix(
    degree: int, knots: ArrayLike, u: ArrayLike, deriv: int = 0, sparse: bool = False
) -> Any:
    """The (n, n_ctrl) matrix of basis functions (or their ``deriv``-th derivatives) at u.

    Row a holds N_{i,p}(u_a) for all i; it is banded (p + 1 non-zeros per row). Dense
    ndarray by default, scipy.sparse CSR with ``sparse=True``. Curve points are
    ``basis_matrix(...) @ Pw``.
    """
    kn = np.asarray(knots, dtype=np.float64)
    uu = np.atleast_1d(np.asarray(u, dtype=np.float64))
    p = int(degree)
    n_ctrl = len(kn) - p - 1
    span = find_span(p, kn, uu)
    if deriv == 0:
        vals = basis_funs(span, uu, p, kn)
    else:
        vals = ders_basis_funs(span, uu, p, deriv, kn)[:, deriv, :]
    cols = span[:, None] - p + np.arange(p + 1)
    if sparse:
        from scipy.sparse import csr_matrix

        indptr = np.arange(len(uu) + 1) * (p + 1)
        return csr_matrix((vals.ravel(), cols.ravel(), indptr), shape=(len(uu), n_ctrl))
    out = np.zeros((len(uu), n_ctrl))
    np.put_along_axis(out, cols, vals, axis=1)
    return out


def _check_params(u: ArrayLike, knots: F64, degree: int, name: str = "u") -> F64:
    uu = np.atleast_1d(np.asarray(u, dtype=np.float64)).ravel()
    a, b = knots[degree], knots[-degree - 1]
    eps = 1e-12 * max(1.0, abs(a), abs(b))
    lo, hi = uu.min(initial=a), uu.max(initial=b)  # NaN and inf propagate into these
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise EnvshadeError(f"parameter {name}: must be finite")
    if lo < a - eps or hi > b + eps:
        bad = lo if lo < a - eps else hi
        raise EnvshadeError(f"parameter {name}={bad:g} outside the domain [{a:g}, {b:g}]")
    if lo < a or hi > b:
        uu = np.clip(uu, a, b)
    return uu


def _rational_curve_ders(aders: F64, order: int) -> F64:
    """A4.2: Cartesian derivatives from homogeneous ones. aders (d+1, n, dim+1) -> (d+1, n, dim)."""
    a = aders[..., :-1]
    w = aders[..., -1:]
    ck = np.empty_like(a)
    for k in range(order + 1):
        v = a[k].copy()
        for i in range(1, k + 1):
            v -= comb(k, i, exact=True) * w[i] * ck[k - i]
        ck[k] = v / w[0]
    return ck


def _rational_surface_ders(aders: F64, order: int) -> F64:
    """A4.4 on the full (d+1) x (d+1) table: (d+1, d+1, n, dim+1) -> (d+1, d+1, n, dim)."""
    a = aders[..., :-1]
    w = aders[..., -1:]
    skl = np.empty_like(a)
    for k in range(order + 1):
        for ll in range(order + 1):
            v = a[k, ll].copy()
            for j in range(1, ll + 1):
                v -= comb(ll, j, exact=True) * w[0, j] * skl[k, ll - j]
            for i in range(1, k + 1):
                v -= comb(k, i, exact=True) * w[i, 0] * skl[k - i, ll]
                v2 = np.zeros_like(v)
                for j in range(1, ll + 1):
                    v2 += comb(ll, j, exact=True) * w[i, j] * skl[k - i, ll - j]
                v -= comb(k, i, exact=True) * v2
            skl[k, ll] = v / w[0, 0]
    return skl
