"""NURBS curves and surfaces: evaluation, derivatives and knot algorithms, vectorized.

Follows Piegl & Tiller, "The NURBS Book" (2nd ed., 1997): A2.1 FindSpan, A2.2 BasisFuns,
A2.3 DersBasisFuns, A3.1-A3.6 / A4.1-A4.4 points and (rational) derivatives, A5.1 knot
insertion, A5.4 knot refinement, A5.6/A5.7 Bézier decomposition (through refinement), A5.9
degree elevation. Every algorithm that takes parameters takes an array of them: the index
logic of the book's loops depends only on the degree, so each loop runs over the degree while
the arithmetic runs over all parameters at once (arrays of shape (n,)). No Python loop runs per
point.

Representation: a curve of degree p has n control points P_i (n, dim), optional weights w_i > 0
(n,), and a full clamped knot vector U of length n + p + 1 (first and last p + 1 knots equal).
Internally the rational algorithms work on homogeneous points Pw_i = (w_i P_i, w_i) (n, dim+1),
weights last. A surface has control points (nu, nv, dim) whose first index runs with u.
Objects are immutable: every operation returns a new curve or surface.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import comb

from ..checks import as_array, as_int
from ..errors import EnvshadeError

__all__ = [
    "NurbsCurve",
    "NurbsSurface",
    "find_span",
    "basis_funs",
    "ders_basis_funs",
    "basis_matrix",
    "validate_knots",
    "insert_knot_rows",
    "refine_knots_rows",
    "elevate_degree_rows",
]

F64 = NDArray[np.float64]


def _ro(a: NDArray[Any]) -> NDArray[Any]:
    a = np.array(a, dtype=np.float64, copy=True)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------------
# Basis functions (chapter 2)
# --------------------------------------------------------------------------------------------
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


# --------------------------------------------------------------------------------------------
# Knot algorithms on "rows": control arrays (n, D) where D may flatten a whole surface column.
# --------------------------------------------------------------------------------------------
def _multiplicity(knots: F64, u: float) -> int:
    return int(np.count_nonzero(knots == u))


def insert_knot_rows(degree: int, knots: F64, pw: F64, u: float, times: int = 1) -> tuple[F64, F64]:
    """A5.1 CurveKnotIns: insert u ``times`` times. pw (n, D) homogeneous -> (knots', pw')."""
    p = degree
    n = len(pw) - 1
    k = int(find_span(p, knots, np.array([u]))[0])
    s = _multiplicity(knots, u)
    r = int(times)
    if r <= 0:
        return knots.copy(), pw.copy()
    if r + s > p:
        raise EnvshadeError(
            f"cannot insert knot {u:g} {r} times: multiplicity {s} + {r} exceeds degree {p}"
        )
    uq = np.concatenate([knots[: k + 1], np.full(r, u), knots[k + 1 :]])
    qw = np.empty((n + r + 1,) + pw.shape[1:])
    qw[: k - p + 1] = pw[: k - p + 1]
    qw[k - s + r :] = pw[k - s :]
    rw = pw[k - p : k - s + 1].copy()
    big_l = k - p
    for j in range(1, r + 1):
        big_l = k - p + j
        ii = np.arange(p - j - s + 1)
        alpha = (u - knots[big_l + ii]) / (knots[ii + k + 1] - knots[big_l + ii])
        sh = (-1,) + (1,) * (pw.ndim - 1)
        alpha = alpha.reshape(sh)
        rw[: p - j - s + 1] = alpha * rw[1 : p - j - s + 2] + (1.0 - alpha) * rw[: p - j - s + 1]
        qw[big_l] = rw[0]
        qw[k + r - j - s] = rw[p - j - s]
    for i in range(big_l + 1, k - s):
        qw[i] = rw[i - big_l]
    return uq, qw


def refine_knots_rows(degree: int, knots: F64, pw: F64, new: ArrayLike) -> tuple[F64, F64]:
    """A5.4 RefineKnotVectCurve: insert all knots of ``new`` (any order) at once."""
    x = np.sort(np.asarray(new, dtype=np.float64).ravel())
    if x.size == 0:
        return knots.copy(), pw.copy()
    p = degree
    n = len(pw) - 1
    m = n + p + 1
    r = len(x) - 1
    a = int(find_span(p, knots, x[:1])[0])
    b = int(find_span(p, knots, x[-1:])[0]) + 1
    qw = np.zeros((n + r + 2,) + pw.shape[1:])
    ub = np.zeros(m + r + 2)
    qw[: a - p + 1] = pw[: a - p + 1]
    qw[b + r : n + r + 2] = pw[b - 1 : n + 1]
    ub[: a + 1] = knots[: a + 1]
    ub[b + p + r + 1 :] = knots[b + p :]
    i = b + p - 1
    k = b + p + r
    for j in range(r, -1, -1):
        while x[j] <= knots[i] and i > a:
            qw[k - p - 1] = pw[i - p - 1]
            ub[k] = knots[i]
            k -= 1
            i -= 1
        qw[k - p - 1] = qw[k - p]
        for ll in range(1, p + 1):
            ind = k - p + ll
            alfa = ub[k + ll] - x[j]
            if abs(alfa) == 0.0:
                qw[ind - 1] = qw[ind]
            else:
                alfa = alfa / (ub[k + ll] - knots[i - p + ll])
                qw[ind - 1] = alfa * qw[ind - 1] + (1.0 - alfa) * qw[ind]
        ub[k] = x[j]
        k -= 1
    return ub, qw


def elevate_degree_rows(degree: int, knots: F64, pw: F64, t: int = 1) -> tuple[F64, F64]:
    """A5.9 DegreeElevateCurve: raise the degree by t. Returns (knots', pw') of degree p + t.

    Each distinct knot's multiplicity grows by t; the curve is unchanged.
    """
    p = degree
    if t <= 0:
        return knots.copy(), pw.copy()
    u = knots
    n = len(pw) - 1
    m = n + p + 1
    ph = p + t
    ph2 = ph // 2
    bez = np.zeros((ph + 1, p + 1))
    bez[0, 0] = bez[ph, p] = 1.0
    for i in range(1, ph2 + 1):
        inv = 1.0 / comb(ph, i, exact=True)
        for j in range(max(0, i - t), min(p, i) + 1):
            bez[i, j] = inv * comb(p, j, exact=True) * comb(t, i - j, exact=True)
    for i in range(ph2 + 1, ph):
        for j in range(max(0, i - t), min(p, i) + 1):
            bez[i, j] = bez[ph - i, p - j]
    n_seg = len(np.unique(u)) - 1
    rest = pw.shape[1:]
    qw = np.zeros((len(pw) + n_seg * t + t + 1,) + rest)  # generous; trimmed at the end
    uh = np.zeros(len(knots) + (n_seg + 1) * t + 1)
    bpts = np.zeros((p + 1,) + rest)
    ebpts = np.zeros((ph + 1,) + rest)
    nextb = np.zeros((max(p - 1, 1),) + rest)
    alfs = np.zeros(max(p - 1, 1))
    mh = ph
    kind = ph + 1
    r = -1
    a = p
    b = p + 1
    cind = 1
    ua = u[0]
    qw[0] = pw[0]
    uh[: ph + 1] = ua
    bpts[:] = pw[: p + 1]
    while b < m:
        i = b
        while b < m and u[b] == u[b + 1]:
            b += 1
        mul = b - i + 1
        mh = mh + mul + t
        ubv = u[b]
        oldr = r
        r = p - mul
        lbz = (oldr + 2) // 2 if oldr > 0 else 1
        rbz = ph - (r + 1) // 2 if r > 0 else ph
        if r > 0:
            numer = ubv - ua
            for kk in range(p, mul, -1):
                alfs[kk - mul - 1] = numer / (u[a + kk] - ua)
            for j in range(1, r + 1):
                save = r - j
                s = mul + j
                for kk in range(p, s - 1, -1):
                    bpts[kk] = alfs[kk - s] * bpts[kk] + (1.0 - alfs[kk - s]) * bpts[kk - 1]
                nextb[save] = bpts[p]
        for i in range(lbz, ph + 1):
            lo, hi = max(0, i - t), min(p, i)
            ebpts[i] = np.tensordot(bez[i, lo : hi + 1], bpts[lo : hi + 1], axes=1)
        if oldr > 1:
            first = kind - 2
            last = kind
            den = ubv - ua
            bet = (ubv - uh[kind - 1]) / den
            for tr in range(1, oldr):
                i = first
                j = last
                kj = j - kind + 1
                while j - i > tr:
                    if i < cind:
                        alf = (ubv - uh[i]) / (ua - uh[i])
                        qw[i] = alf * qw[i] + (1.0 - alf) * qw[i - 1]
                    if j >= lbz:
                        if j - tr <= kind - ph + oldr:
                            gam = (ubv - uh[j - tr]) / den
                            ebpts[kj] = gam * ebpts[kj] + (1.0 - gam) * ebpts[kj + 1]
                        else:
                            ebpts[kj] = bet * ebpts[kj] + (1.0 - bet) * ebpts[kj + 1]
                    i += 1
                    j -= 1
                    kj -= 1
                first -= 1
                last += 1
        if a != p:
            for _ in range(ph - oldr):
                uh[kind] = ua
                kind += 1
        for j in range(lbz, rbz + 1):
            qw[cind] = ebpts[j]
            cind += 1
        if b < m:
            for j in range(r):
                bpts[j] = nextb[j]
            for j in range(r, p + 1):
                bpts[j] = pw[b - p + j]
            a = b
            b += 1
            ua = ubv
        else:
            for i in range(ph + 1):
                uh[kind + i] = ubv
    nh = mh - ph - 1
    return uh[: mh + 1].copy(), qw[: nh + 1].copy()


def _decompose_rows(degree: int, knots: F64, pw: F64) -> tuple[F64, F64]:
    """Bézier decomposition (A5.6 by refinement): breakpoints (s+1,) and segments (s, p+1, D)."""
    p = degree
    brk, counts = np.unique(knots, return_counts=True)
    interior = brk[1:-1]
    need = p - counts[1:-1]
    x = np.repeat(interior, np.maximum(need, 0))
    _, qw = refine_knots_rows(p, knots, pw, x)
    n_seg = len(brk) - 1
    idx = np.arange(n_seg)[:, None] * p + np.arange(p + 1)
    return brk, qw[idx]


def _split_rows(degree: int, knots: F64, pw: F64, u: float) -> tuple[tuple[F64, F64], ...]:
    p = degree
    if not knots[p] < u < knots[-p - 1]:
        raise EnvshadeError(
            f"split parameter {u:g} must lie inside the domain ({knots[p]:g}, {knots[-p - 1]:g})"
        )
    s = _multiplicity(knots, u)
    kn, qw = insert_knot_rows(p, knots, pw, u, p - s) if s < p else (knots, pw)
    k = int(np.flatnonzero(kn == u)[-1])
    left = (np.concatenate([kn[: k + 1], [u]]), qw[: k - p + 1].copy())
    right = (np.concatenate([[u], kn[k - p + 1 :]]), qw[k - p :].copy())
    return left, right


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


# --------------------------------------------------------------------------------------------
# Surfaces
# --------------------------------------------------------------------------------------------
class NurbsSurface(_ControlNet):
    """An immutable tensor-product NURBS surface.

    degree_u, degree_v : int >= 1;  knots_u (nu + p + 1,), knots_v (nv + q + 1,) full clamped;
    control_points : (nu, nv, dim) with the first index running with u;
    weights : (nu, nv) positive, or None (polynomial).
    """

    __slots__ = ("_p", "_q", "_u", "_v")

    def __init__(
        self,
        degree_u: int,
        degree_v: int,
        knots_u: ArrayLike,
        knots_v: ArrayLike,
        control_points: ArrayLike,
        weights: ArrayLike | None = None,
    ) -> None:
        cp = as_array("control_points", control_points)
        if cp.ndim != 3:
            raise EnvshadeError(f"control_points: must be (nu, nv, dim), got shape {cp.shape}")
        self._p = as_int("degree_u", degree_u, lo=1)
        self._q = as_int("degree_v", degree_v, lo=1)
        self._u = _ro(validate_knots(self._p, knots_u, cp.shape[0], "knots_u"))
        self._v = _ro(validate_knots(self._q, knots_v, cp.shape[1], "knots_v"))
        self._set_net(cp, weights)

    @classmethod
    def from_homogeneous(
        cls,
        degree_u: int,
        degree_v: int,
        knots_u: ArrayLike,
        knots_v: ArrayLike,
        pw: ArrayLike,
        rational: bool = True,
    ) -> NurbsSurface:
        h = np.asarray(pw, dtype=np.float64)
        w = h[..., -1]
        if np.any(w <= 0):
            raise EnvshadeError("weights: homogeneous weights must be positive")
        return cls(degree_u, degree_v, knots_u, knots_v, h[..., :-1] / w[..., None],
                   w if rational else None)  # fmt: skip

    # -- properties ----------------------------------------------------------------------
    @property
    def degree_u(self) -> int:
        return self._p

    @property
    def degree_v(self) -> int:
        return self._q

    @property
    def knots_u(self) -> F64:
        return self._u

    @property
    def knots_v(self) -> F64:
        return self._v

    @property
    def domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """((u0, u1), (v0, v1))."""
        p, q = self._p, self._q
        return (
            (float(self._u[p]), float(self._u[-p - 1])),
            (float(self._v[q]), float(self._v[-q - 1])),
        )

    def _new(
        self, ku: F64, kv: F64, pw: F64, p: int | None = None, q: int | None = None
    ) -> NurbsSurface:
        return NurbsSurface.from_homogeneous(
            self._p if p is None else p, self._q if q is None else q, ku, kv, pw, self.is_rational
        )

    # -- evaluation ---------------------------------------------------------------------
    def evaluate_grid(self, us: ArrayLike, vs: ArrayLike) -> F64:
        """Points on the tensor grid us x vs: (len(us), len(vs), dim).

        Basis matrices Nu (len(us), nu) and Nv (len(vs), nv) are built once; the homogeneous
        net is contracted with Nv (one dense product over all coordinates), then with Nu
        span by span (each row of Nu has only p + 1 non-zeros, so rows sharing a knot span
        multiply the same p + 1 rows: one small product per span instead of a dense one),
        and finally divided by the weight: S = (Nu (w P) Nv^T) / (Nu w Nv^T).
        """
        uu = _check_params(us, self._u, self._p, "u")
        vv = _check_params(vs, self._v, self._q, "v")
        nv = basis_matrix(self._q, self._v, vv)
        src = self._cp if self._w is None else self._pw
        n_u, n_v, d1 = src.shape
        t = nv @ src.transpose(1, 0, 2).reshape(n_v, n_u * d1)  # (b, nu * D)
        t = np.ascontiguousarray(t.reshape(-1, n_u, d1).transpose(1, 0, 2).reshape(n_u, -1))
        p = self._p
        span = find_span(p, self._u, uu)
        vals = basis_funs(span, uu, p, self._u)  # (a, p+1)
        out = np.empty((len(uu), t.shape[1]))
        if len(uu) > 1 and np.all(span[1:] >= span[:-1]):  # sorted: spans are row ranges
            cuts = np.flatnonzero(np.diff(span)) + 1
            starts = np.r_[0, cuts]
            ends = np.r_[cuts, len(uu)]
            for a, b in zip(starts.tolist(), ends.tolist(), strict=True):  # one per span
                k = int(span[a])
                np.matmul(vals[a:b], t[k - p : k + 1], out=out[a:b])
        else:
            for k in np.unique(span).tolist():  # one product per knot span
                rows = np.flatnonzero(span == k)
                out[rows] = vals[rows] @ t[k - p : k + 1]
        out3 = out.reshape(len(uu), len(vv), d1)
        if self._w is None:
            return out3
        return out3[..., :-1] / out3[..., -1:]

    def grid_derivatives(self, us: ArrayLike, vs: ArrayLike, order: int = 1) -> F64:
        """Grid derivatives (order+1, order+1, len(us), len(vs), dim); [k, l] = d^k_u d^l_v S."""
        uu = _check_params(us, self._u, self._p, "u")
        vv = _check_params(vs, self._v, self._q, "v")
        a = np.empty((order + 1, order + 1, len(uu), len(vv), self.dim + 1))
        nvs = [basis_matrix(self._q, self._v, vv, ll) for ll in range(order + 1)]
        for k in range(order + 1):
            nu = basis_matrix(self._p, self._u, uu, k)
            tmp = np.einsum("ai,ijd->ajd", nu, self._pw)
            for ll in range(order + 1):
                a[k, ll] = np.einsum("ajd,bj->abd", tmp, nvs[ll])
        if self._w is None:
            return a[..., :-1]
        return _rational_surface_ders(a, order)

    def evaluate(self, u: ArrayLike, v: ArrayLike) -> F64:
        """Points at paired parameters u, v (n,) -> (n, dim) (A3.5 / A4.3, vectorized)."""
        uu = _check_params(u, self._u, self._p, "u")
        vv = _check_params(v, self._v, self._q, "v")
        if uu.shape != vv.shape:
            raise EnvshadeError(f"u and v must have the same length ({uu.size} != {vv.size})")
        p, q = self._p, self._q
        su = find_span(p, self._u, uu)
        sv = find_span(q, self._v, vv)
        bu = basis_funs(su, uu, p, self._u)
        bv = basis_funs(sv, vv, q, self._v)
        src = self._cp if self._w is None else self._pw
        jv = sv[:, None] - q + np.arange(q + 1)
        out = np.zeros((len(uu), src.shape[2]))
        for i in range(p + 1):
            rows = src[(su - p + i)[:, None], jv]  # (n, q+1, D)
            out += bu[:, i, None] * np.einsum("nj,njd->nd", bv, rows)
        if self._w is None:
            return out
        return out[:, :-1] / out[:, -1:]

    def derivatives(self, u: ArrayLike, v: ArrayLike, order: int = 1) -> F64:
        """Partial derivatives at paired (u, v): (order+1, order+1, n, dim), [k, l] = d^k_u d^l_v S.

        A3.6 on homogeneous points, then A4.4 for the rational quotient; the full square table
        is returned (entries with k + l > order are exact too).
        """
        uu = _check_params(u, self._u, self._p, "u")
        vv = _check_params(v, self._v, self._q, "v")
        if uu.shape != vv.shape:
            raise EnvshadeError(f"u and v must have the same length ({uu.size} != {vv.size})")
        chunk = 1 << 15  # bounded memory: (chunk, p+1, q+1, D) control blocks at a time
        if len(uu) > chunk:
            parts = [
                self.derivatives(uu[s : s + chunk], vv[s : s + chunk], order)
                for s in range(0, len(uu), chunk)
            ]
            return np.concatenate(parts, axis=2)
        p, q = self._p, self._q
        su = find_span(p, self._u, uu)
        sv = find_span(q, self._v, vv)
        du = ders_basis_funs(su, uu, p, order, self._u)  # (n, d+1, p+1)
        dv = ders_basis_funs(sv, vv, q, order, self._v)
        src = self._cp if self._w is None else self._pw
        iu = su[:, None, None] - p + np.arange(p + 1)[:, None]
        jv = sv[:, None, None] - q + np.arange(q + 1)[None, :]
        block = src[iu, jv]  # (n, p+1, q+1, D)
        a = np.einsum("nki,nlj,nijd->klnd", du, dv, block, optimize=True)
        if self._w is None:
            return a
        return _rational_surface_ders(a, order)

    def normals(self, u: ArrayLike, v: ArrayLike) -> F64:
        """Unit normals S_u x S_v at paired (u, v), (n, 3).

        Where S_u x S_v vanishes (a collapsed edge such as a sphere's pole) the limit normal
        S_uv x S_v + S_u x S_uv is used (or S_uu x S_vv when that vanishes too), its sign taken
        from the normal at a point nudged into the domain.
        """
        uu = _check_params(u, self._u, self._p, "u")
        vv = _check_params(v, self._v, self._q, "v")
        d = self.derivatives(uu, vv, 1)
        n = np.cross(d[1, 0], d[0, 1])
        return self._fix_degenerate(uu, vv, n)

    def _fix_degenerate(self, uu: F64, vv: F64, n: F64) -> F64:
        """Replace vanishing normals (n, 3) by their limits; returns unit normals."""
        pts = self._cp.reshape(-1, self.dim)
        scale = max(float(np.ptp(pts, axis=0).max()), 1e-300) ** 2
        small = np.linalg.norm(n, axis=-1) < 1e-10 * scale
        if np.any(small):
            us, vs = uu[small], vv[small]
            d = self.derivatives(us, vs, 2)
            su, sv = d[1, 0], d[0, 1]
            alt = np.cross(d[1, 1], sv) + np.cross(su, d[1, 1])
            tiny = np.linalg.norm(alt, axis=-1) < 1e-10 * scale
            alt = np.where(tiny[:, None], np.cross(d[2, 0], d[0, 2]), alt)
            (a0, a1), (b0, b1) = self.domain
            h = 1e-5
            un = np.clip(us + h * (a1 - a0) * np.sign(0.5 * (a0 + a1) - us), a0, a1)
            vn = np.clip(vs + h * (b1 - b0) * np.sign(0.5 * (b0 + b1) - vs), b0, b1)
            dn = self.derivatives(un, vn, 1)
            ref = np.cross(dn[1, 0], dn[0, 1])
            sgn = np.where(np.einsum("nx,nx->n", alt, ref) < 0, -1.0, 1.0)
            alt = alt * sgn[:, None]
            bad = np.linalg.norm(alt, axis=-1) < 1e-10 * scale
            alt = np.where(bad[:, None], ref, alt)
            n = n.copy()
            n[small] = alt
        return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-300)

    def __call__(self, u: ArrayLike, v: ArrayLike) -> F64:
        return self.evaluate(u, v)

    # -- knot algorithms (a direction at a time, the other direction rides along) --------
    def _rows(self, direction: str) -> tuple[int, F64, F64]:
        if direction == "u":
            return self._p, self._u, self._pw.reshape(self._pw.shape[0], -1)
        if direction == "v":
            pw = np.ascontiguousarray(self._pw.transpose(1, 0, 2))
            return self._q, self._v, pw.reshape(pw.shape[0], -1)
        raise EnvshadeError(f"direction must be 'u' or 'v', got {direction!r}")

    def _from_rows(self, direction: str, kn: F64, rows: F64, deg: int) -> NurbsSurface:
        d1 = self._pw.shape[2]
        if direction == "u":
            pw = rows.reshape(rows.shape[0], self._pw.shape[1], d1)
            return self._new(kn, self._v, pw, p=deg)
        pw = rows.reshape(rows.shape[0], self._pw.shape[0], d1).transpose(1, 0, 2)
        return self._new(self._u, kn, pw, q=deg)

    def insert_knot(self, t: float, times: int = 1, direction: str = "u") -> NurbsSurface:
        """A5.3 (SurfaceKnotIns): insert a knot in the u or v direction."""
        deg, kn, rows = self._rows(direction)
        _check_params([t], kn, deg, direction)
        k2, r2 = insert_knot_rows(deg, kn, rows, float(t), times)
        return self._from_rows(direction, k2, r2, deg)

    def refine(self, new_knots: ArrayLike, direction: str = "u") -> NurbsSurface:
        """A5.5 (RefineKnotVectSurface): insert many knots in one direction."""
        deg, kn, rows = self._rows(direction)
        x = np.asarray(new_knots, dtype=np.float64).ravel()
        _check_params(x, kn, deg, "new_knots")
        k2, r2 = refine_knots_rows(deg, kn, rows, x)
        return self._from_rows(direction, k2, r2, deg)

    def elevate(self, times: int = 1, direction: str = "u") -> NurbsSurface:
        """A5.10 (DegreeElevateSurface): raise the degree in one direction."""
        deg, kn, rows = self._rows(direction)
        k2, r2 = elevate_degree_rows(deg, kn, rows, int(times))
        return self._from_rows(direction, k2, r2, deg + int(times))

    def bezier_patches(self) -> tuple[F64, F64, F64]:
        """Bézier decomposition: (u breaks, v breaks, patches (su, sv, p+1, q+1, dim+1)).

        Patch [a, b] is the rational Bézier patch on [ubreaks[a], ubreaks[a+1]] x
        [vbreaks[b], vbreaks[b+1]], homogeneous (weights last).
        """
        p, q = self._p, self._q
        d1 = self._pw.shape[2]
        bu, segu = _decompose_rows(p, self._u, self._pw.reshape(self._pw.shape[0], -1))
        segu = segu.reshape(len(bu) - 1, p + 1, -1, d1)  # (su, p+1, nv, D)
        rows = segu.transpose(2, 0, 1, 3).reshape(segu.shape[2], -1)  # (nv, su*(p+1)*D)
        bv, segv = _decompose_rows(q, self._v, rows)  # (sv, q+1, su*(p+1)*D)
        segv = segv.reshape(len(bv) - 1, q + 1, len(bu) - 1, p + 1, d1)
        return bu, bv, np.ascontiguousarray(segv.transpose(2, 0, 3, 1, 4))

    def decompose(self) -> list[list[NurbsSurface]]:
        """The Bézier patches as surfaces, [i][j] on the i-th u and j-th v interval."""
        bu, bv, pat = self.bezier_patches()
        p, q = self._p, self._q
        out = []
        for i in range(len(bu) - 1):
            ku = np.r_[np.full(p + 1, bu[i]), np.full(p + 1, bu[i + 1])]
            row = []
            for j in range(len(bv) - 1):
                kv = np.r_[np.full(q + 1, bv[j]), np.full(q + 1, bv[j + 1])]
                row.append(self._new(ku, kv, pat[i, j]))
            out.append(row)
        return out

    def reverse(self, direction: str = "u") -> NurbsSurface:
        """The same surface with one parameter direction reversed (flips the normal)."""
        deg, kn, rows = self._rows(direction)
        return self._from_rows(direction, kn[0] + kn[-1] - kn[::-1], rows[::-1], deg)

    def swap_uv(self) -> NurbsSurface:
        """S'(u, v) = S(v, u) (flips the normal)."""
        return self._new(self._v, self._u, self._pw.transpose(1, 0, 2), p=self._q, q=self._p)

    def split(self, t: float, direction: str = "u") -> tuple[NurbsSurface, NurbsSurface]:
        """Two surfaces split at parameter t of the given direction."""
        deg, kn, rows = self._rows(direction)
        (kl, rl), (kr, rr) = _split_rows(deg, kn, rows, float(t))
        return self._from_rows(direction, kl, rl, deg), self._from_rows(direction, kr, rr, deg)

    def transformed(self, matrix: ArrayLike) -> NurbsSurface:
        return NurbsSurface(self._p, self._q, self._u, self._v, self._moved_points(matrix), self._w)

    def __repr__(self) -> str:
        kind = "rational" if self.is_rational else "polynomial"
        nu, nv = self._cp.shape[:2]
        return (
            f"NurbsSurface(degree {self._p}x{self._q}, {nu}x{nv} {kind} control points, "
            f"dim {self.dim})"
        )
