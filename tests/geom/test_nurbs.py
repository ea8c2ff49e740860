"""NURBS curves and surfaces: geomdl agreement, invariances, derivatives, validation."""

from __future__ import annotations

import numpy as np
import pytest
from geomdl import NURBS

from envshade.errors import EnvshadeError
from envshade.geom.nurbs import (
    NurbsCurve,
    NurbsSurface,
    basis_funs,
    basis_matrix,
    ders_basis_funs,
    find_span,
)


def random_knots(rng: np.random.Generator, p: int, n: int, repeat: bool = True) -> np.ndarray:
    inner = np.sort(rng.uniform(0.05, 0.95, n - p - 1))
    if repeat and p >= 2 and len(inner) >= 2:
        inner[1] = inner[0]  # a double knot
        inner = np.sort(inner)
    return np.r_[np.zeros(p + 1), inner, np.ones(p + 1)]


def random_curve(rng: np.random.Generator, p: int, dim: int = 3) -> NurbsCurve:
    n = p + 1 + int(rng.integers(1, 6))
    return NurbsCurve(
        p, random_knots(rng, p, n), rng.normal(size=(n, dim)), rng.uniform(0.5, 2.0, n)
    )


def random_surface(rng: np.random.Generator, p: int, q: int) -> NurbsSurface:
    nu = p + 1 + int(rng.integers(1, 4))
    nv = q + 1 + int(rng.integers(1, 4))
    return NurbsSurface(
        p,
        q,
        random_knots(rng, p, nu),
        random_knots(rng, q, nv),
        rng.normal(size=(nu, nv, 3)),
        rng.uniform(0.5, 2.0, (nu, nv)),
    )


def geomdl_curve(c: NurbsCurve) -> NURBS.Curve:
    g = NURBS.Curve(normalize_kv=False)
    g.degree = c.degree
    g.ctrlpts = c.control_points.tolist()
    g.weights = c.weights.tolist()
    g.knotvector = c.knots.tolist()
    return g


def geomdl_surface(s: NurbsSurface) -> NURBS.Surface:
    g = NURBS.Surface(normalize_kv=False)
    g.degree_u, g.degree_v = s.degree_u, s.degree_v
    nu, nv = s.control_points.shape[:2]
    g.ctrlpts_size_u, g.ctrlpts_size_v = nu, nv
    g.ctrlpts = s.control_points.reshape(-1, 3).tolist()  # v runs fastest
    g.weights = s.weights.ravel().tolist()
    g.knotvector_u = s.knots_u.tolist()
    g.knotvector_v = s.knots_v.tolist()
    return g


@pytest.mark.parametrize("p", [1, 2, 3, 4, 5])
def test_curve_matches_geomdl(p: int) -> None:
    rng = np.random.default_rng(10 + p)
    for _ in range(3):
        c = random_curve(rng, p)
        g = geomdl_curve(c)
        u = np.r_[0.0, 1.0, c.knots[p + 1], rng.uniform(0, 1, 7)]
        ours = c.derivatives(u, 2)
        ref = np.array([g.derivatives(float(x), order=2) for x in u]).transpose(1, 0, 2)
        scale = np.abs(ref).max(axis=(1, 2), keepdims=True)
        assert np.abs(ours - ref).max() / scale.max() < 1e-10
        assert np.all(np.abs(ours - ref) <= 1e-10 * np.maximum(scale, 1.0))
        np.testing.assert_allclose(c.evaluate(u), ours[0], atol=1e-14)


@pytest.mark.parametrize(("p", "q"), [(1, 1), (2, 3), (3, 3), (4, 2), (5, 5), (1, 5)])
def test_surface_matches_geomdl(p: int, q: int) -> None:
    rng = np.random.default_rng(100 + 7 * p + q)
    s = random_surface(rng, p, q)
    g = geomdl_surface(s)
    u = np.r_[0.0, 1.0, rng.uniform(0, 1, 5)]
    v = np.r_[1.0, 0.0, rng.uniform(0, 1, 5)]
    ours = s.derivatives(u, v, 2)
    ref = np.array([g.derivatives(float(a), float(b), order=2) for a, b in zip(u, v, strict=True)])
    ref = ref.transpose(1, 2, 0, 3)  # (k, l, n, 3)
    for k in range(3):
        for ll in range(3 - k):
            scale = max(1.0, float(np.abs(ref[k, ll]).max()))
            assert np.abs(ours[k, ll] - ref[k, ll]).max() <= 1e-10 * scale, (k, ll)
    np.testing.assert_allclose(s.evaluate(u, v), ours[0, 0], atol=1e-13)
    grid = s.evaluate_grid(u, v)
    np.testing.assert_allclose(grid[np.arange(len(u)), np.arange(len(v))], ours[0, 0], atol=1e-13)


def test_partition_of_unity_and_basis_derivatives() -> None:
    rng = np.random.default_rng(3)
    for p in range(1, 6):
        kn = random_knots(rng, p, p + 6)
        u = rng.uniform(0, 1, 200)
        u[:2] = 0.0, 1.0
        span = find_span(p, kn, u)
        nb = basis_funs(span, u, p, kn)
        np.testing.assert_allclose(nb.sum(axis=1), 1.0, atol=1e-14)
        assert np.all(nb >= -1e-15)
        d = ders_basis_funs(span, u, p, 2, kn)
        np.testing.assert_allclose(d[:, 0], nb, atol=1e-15)
        np.testing.assert_allclose(d[:, 1].sum(axis=1), 0.0, atol=1e-9)
        dense = basis_matrix(p, kn, u)
        np.testing.assert_allclose(dense.sum(axis=1), 1.0, atol=1e-14)
        sparse = basis_matrix(p, kn, u, sparse=True)
        np.testing.assert_array_equal(sparse.toarray(), dense)


def test_derivatives_match_finite_differences() -> None:
    rng = np.random.default_rng(4)
    c = random_curve(rng, 4)
    u = np.array([0.13, 0.41, 0.77])
    h = 1e-5
    d = c.derivatives(u, 3)
    fd1 = (c.evaluate(u + h) - c.evaluate(u - h)) / (2 * h)
    fd2 = (c.evaluate(u + h) - 2 * c.evaluate(u) + c.evaluate(u - h)) / h**2
    fd3 = (c.derivatives(u + h, 2)[2] - c.derivatives(u - h, 2)[2]) / (2 * h)
    np.testing.assert_allclose(d[1], fd1, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(d[2], fd2, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(d[3], fd3, rtol=1e-5, atol=1e-5)
    s = random_surface(rng, 3, 2)
    uu, vv = np.array([0.3, 0.6]), np.array([0.25, 0.8])
    sd = s.derivatives(uu, vv, 2)
    fdu = (s.evaluate(uu + h, vv) - s.evaluate(uu - h, vv)) / (2 * h)
    fdv = (s.evaluate(uu, vv + h) - s.evaluate(uu, vv - h)) / (2 * h)
    fduv = (s.derivatives(uu, vv + h, 1)[1, 0] - s.derivatives(uu, vv - h, 1)[1, 0]) / (2 * h)
    np.testing.assert_allclose(sd[1, 0], fdu, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(sd[0, 1], fdv, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(sd[1, 1], fduv, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(sd[2, 2], sd[2, 2], atol=0)  # full table is finite
    assert np.all(np.isfinite(sd))


@pytest.mark.parametrize("p", [1, 2, 3, 5])
def test_curve_knot_operations_keep_the_geometry(p: int) -> None:
    rng = np.random.default_rng(20 + p)
    c = random_curve(rng, p)
    t = np.linspace(0, 1, 257)
    ref = c.evaluate(t)
    new = [0.1, 0.35, 0.35, 0.9] if p > 1 else [0.1, 0.35, 0.9]
    existing = c.knots[p + 1]  # an interior knot, raised to full multiplicity p
    variants = [
        c.insert_knot(0.37, min(p, 2)),
        c.insert_knot(float(existing), p - int(np.sum(c.knots == existing))),
        c.refine(new),
        c.elevate(1),
        c.elevate(3),
    ]
    for v in variants:
        assert np.abs(v.evaluate(t) - ref).max() < 1e-12
    assert variants[3].degree == p + 1
    assert variants[4].n_control == c.n_control + 3 * (len(np.unique(c.knots)) - 1)
    # Bézier decomposition, reversal, split.
    brk, seg = c.bezier_segments()
    from envshade.geom.bezier import rational_bezier_curve

    for k in range(len(seg)):
        tt = np.linspace(brk[k], brk[k + 1], 17)
        loc = (tt - brk[k]) / (brk[k + 1] - brk[k])
        assert np.abs(rational_bezier_curve(seg[k], loc) - c.evaluate(tt)).max() < 1e-12
    assert np.abs(c.reverse().evaluate(1 - t) - ref).max() < 1e-12
    left, right = c.split(0.42)
    assert left.domain == (0.0, 0.42) and right.domain == (0.42, 1.0)
    assert np.abs(left.evaluate(0.42 * t) - c.evaluate(0.42 * t)).max() < 1e-12
    tr = 0.42 + 0.58 * t
    assert np.abs(right.evaluate(tr) - c.evaluate(tr)).max() < 1e-12


def test_surface_knot_operations_keep_the_geometry() -> None:
    rng = np.random.default_rng(7)
    s = random_surface(rng, 3, 2)
    t = np.linspace(0, 1, 41)
    ref = s.evaluate_grid(t, t)
    for v in (
        s.insert_knot(0.3, 2, "u"),
        s.insert_knot(0.6, 1, "v"),
        s.refine([0.2, 0.5, 0.5], "u"),
        s.refine([0.1, 0.7], "v"),
        s.elevate(2, "u"),
        s.elevate(1, "v"),
    ):
        assert np.abs(v.evaluate_grid(t, t) - ref).max() < 1e-12
    bu, bv, pat = s.bezier_patches()
    from envshade.geom.bezier import rational_bezier_patch_grid

    i, j = len(bu) - 2, 0
    uu = np.linspace(bu[i], bu[i + 1], 9)
    vv = np.linspace(bv[j], bv[j + 1], 9)
    loc = rational_bezier_patch_grid(
        pat[i, j], (uu - bu[i]) / (bu[i + 1] - bu[i]), (vv - bv[j]) / (bv[j + 1] - bv[j])
    )
    assert np.abs(loc - s.evaluate_grid(uu, vv)).max() < 1e-12
    a, b = s.split(0.5, "v")
    assert np.abs(a.evaluate_grid(t, 0.5 * t) - s.evaluate_grid(t, 0.5 * t)).max() < 1e-12
    assert (
        np.abs(b.evaluate_grid(t, 0.5 + 0.5 * t) - s.evaluate_grid(t, 0.5 + 0.5 * t)).max() < 1e-12
    )
    r = s.reverse("v")
    assert np.abs(r.evaluate_grid(t, 1 - t) - ref).max() < 1e-12
    sw = s.swap_uv()
    assert np.abs(sw.evaluate_grid(t, t) - ref.transpose(1, 0, 2)).max() < 1e-13


def test_polynomial_paths_match_rational_with_unit_weights() -> None:
    rng = np.random.default_rng(8)
    c = random_curve(rng, 3)
    poly = NurbsCurve(c.degree, c.knots, c.control_points)
    rat = NurbsCurve(c.degree, c.knots, c.control_points, np.ones(c.n_control))
    u = rng.uniform(0, 1, 50)
    np.testing.assert_allclose(poly.evaluate(u), rat.evaluate(u), atol=1e-14)
    np.testing.assert_allclose(poly.derivatives(u, 2), rat.derivatives(u, 2), atol=1e-11)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"knots": [0, 0, 0, 1, 0.5, 1, 1]}, "knots: must be non-decreasing"),
        ({"knots": [0, 0, 1, 1]}, "knots: length 4"),
        ({"weights": [1, 0, 1, 1]}, r"weights\[1\]=0: weights must be positive"),
        ({"weights": [1, -2, 1, 1]}, "weights must be positive"),
        ({"knots": [0, 0, 0.2, 0.5, 1, 1, 1]}, "clamped"),
        ({"degree": 0}, "degree must be >= 1"),
    ],
)
def test_curve_validation(kwargs: dict, match: str) -> None:
    args = {
        "degree": 2,
        "knots": [0, 0, 0, 0.5, 1, 1, 1],
        "control_points": np.zeros((4, 2)),
        "weights": None,
    }
    args.update(kwargs)
    with pytest.raises(EnvshadeError, match=match):
        NurbsCurve(**args)


def test_parameter_range_is_checked() -> None:
    c = NurbsCurve(1, [0, 0, 1, 1], [[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(EnvshadeError, match=r"parameter u=1.5 outside the domain \[0, 1\]"):
        c.evaluate([0.5, 1.5])
    with pytest.raises(EnvshadeError, match="finite"):
        c.evaluate([np.nan])
    np.testing.assert_allclose(c.evaluate([1.0 + 1e-15]), [[1.0, 1.0]])


def test_objects_are_immutable() -> None:
    c = NurbsCurve(1, [0, 0, 1, 1], [[0.0, 0.0], [1.0, 1.0]])
    with pytest.raises(ValueError):
        c.control_points[0, 0] = 5.0
    with pytest.raises(AttributeError):
        c.degree = 3  # type: ignore[misc]


def test_fast_paths_agree_with_the_basis_algorithms() -> None:
    rng = np.random.default_rng(11)
    for p in (1, 2, 3, 5):
        c = random_curve(rng, p)
        for crv in (c, NurbsCurve(p, c.knots, c.control_points)):
            u = rng.uniform(0, 1, 3000)
            u[:3] = 0.0, 1.0, c.knots[p + 1]
            fast = crv.evaluate(u)  # power-basis path (>= POWER_PATH_MIN parameters)
            ref = crv.derivatives(u, 0)[0]  # A2.3 basis functions
            assert np.abs(fast - ref).max() < 1e-13 * max(1.0, np.abs(ref).max())
        s = random_surface(rng, p, 2)
        us = rng.uniform(0, 1, 40)  # unsorted: spans grouped by index
        vs = np.sort(rng.uniform(0, 1, 30))
        g = s.evaluate_grid(us, vs)
        uu, vv = np.meshgrid(us, vs, indexing="ij")
        np.testing.assert_allclose(g.reshape(-1, 3), s.evaluate(uu.ravel(), vv.ravel()), atol=1e-13)
        np.testing.assert_allclose(
            g, s.evaluate_grid(np.sort(us), vs)[np.argsort(np.argsort(us))], atol=1e-13
        )


def test_fast_curve_path_with_clustered_knots() -> None:
    rng = np.random.default_rng(12)
    kn = np.r_[np.zeros(4), 0.5, 0.5 + 1e-9, 0.5 + 2e-9, 0.7, np.ones(4)]
    c = NurbsCurve(3, kn, rng.normal(size=(8, 2)), rng.uniform(0.5, 2, 8))
    u = np.r_[rng.uniform(0, 1, 2000), 0.5 + rng.uniform(0, 3e-9, 500), kn[4:8]]
    ref = c.derivatives(u, 0)[0]
    assert np.abs(c.evaluate(u) - ref).max() < 1e-12 * max(1.0, np.abs(ref).max())
