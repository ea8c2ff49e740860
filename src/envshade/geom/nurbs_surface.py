"""NURBS surfaces: tensor-product evaluation, derivatives, normals and knot algorithms.

Piegl & Tiller A3.5-A3.6 / A4.3-A4.4; knot algorithms act on one direction at a time with the
other direction flattened into the rows (:mod:`.nurbs_knots`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..checks import as_array, as_float, as_int
from ..errors import EnvshadeError
from .nurbs_basis import (
    F64,
    _check_params,
    _rational_surface_ders,
    _ro,
    basis_funs,
    basis_matrix,
    ders_basis_funs,
    find_span,
    validate_knots,
)
from .nurbs_curve import _ControlNet
from .nurbs_knots import (
    _decompose_rows,
    _split_rows,
    elevate_degree_rows,
    insert_knot_rows,
    refine_knots_rows,
    removal_tolerance,
    remove_knot_rows,
)

__all__ = ["NurbsSurface"]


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

    def remove_knot(
        self, t: float, times: int = 1, tol: float = 1e-9, direction: str = "u"
    ) -> tuple[NurbsSurface, int]:
        """A5.8 on every row of one direction: knot t removed up to ``times`` times while no
        control row moves the surface more than ``tol`` (Cartesian; eq. 5.30 when rational).

        Returns (surface, removed).
        """
        d = as_float("tol", tol, lo=0.0)
        k = as_int("times", times, lo=1)
        deg, kn, rows = self._rows(direction)
        htol = removal_tolerance(d, self._pw, self.is_rational)
        k2, r2, removed = remove_knot_rows(deg, kn, rows, float(t), k, htol, self._pw.shape[2])
        return (self._from_rows(direction, k2, r2, deg) if removed else self), removed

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
