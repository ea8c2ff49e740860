"""Fitting (envshade.geom.fitting) against geomdl's implementations of the same algorithms."""

from __future__ import annotations

import numpy as np
import pytest
from geomdl import fitting as gfit

from envshade.errors import EnvshadeError
from envshade.geom import fitting as F
from envshade.geom.nurbs_basis import basis_matrix


def walk(rng: np.random.Generator, n: int, dim: int = 3) -> np.ndarray:
    """A random walk: uneven chord lengths, sharp turns."""
    return np.cumsum(rng.normal(size=(n, dim)), axis=0)


@pytest.mark.parametrize("p", [1, 2, 3, 5])
@pytest.mark.parametrize("kind", ["chord", "centripetal"])
def test_interpolate_curve_matches_geomdl(p: int, kind: str) -> None:
    q = walk(np.random.default_rng(p), 30)
    c = F.interpolate_curve(q, p, kind)
    g = gfit.interpolate_curve(q.tolist(), p, centripetal=kind == "centripetal")
    np.testing.assert_allclose(c.knots, g.knotvector, atol=1e-12)
    np.testing.assert_allclose(c.control_points, g.ctrlpts, atol=1e-9)
    # passes through every point at its parameter
    np.testing.assert_allclose(c.evaluate(F.parameters(q, kind)), q, rtol=0, atol=1e-12)


@pytest.mark.parametrize("p,n", [(1, 12), (2, 9), (3, 15), (4, 25)])
@pytest.mark.parametrize("kind", ["chord", "centripetal"])
def test_approximate_curve_matches_geomdl(p: int, n: int, kind: str) -> None:
    q = walk(np.random.default_rng(10 + p), 40, 2)
    c = F.approximate_curve(q, p, n, kind)
    g = gfit.approximate_curve(q.tolist(), p, ctrlpts_size=n, centripetal=kind == "centripetal")
    np.testing.assert_allclose(c.knots, g.knotvector, atol=1e-12)
    np.testing.assert_allclose(c.control_points, g.ctrlpts, atol=1e-9)


def test_least_squares_is_optimal() -> None:
    """Moving any interior control point raises the sum of squared errors (normal equations)."""
    rng = np.random.default_rng(3)
    q = walk(rng, 60)
    c = F.approximate_curve(q, 3, 12)
    u = F.parameters(q)
    n = basis_matrix(3, c.knots, u)
    resid = n @ c.control_points - q
    grad = n[:, 1:-1].T @ resid  # zero at the optimum (ends are fixed)
    assert np.abs(grad).max() < 1e-9 * np.abs(q).max()
    assert np.allclose(c.evaluate([0.0, 1.0]), q[[0, -1]], atol=1e-12)


def test_surfaces_match_geomdl() -> None:
    rng = np.random.default_rng(4)
    g = rng.normal(scale=0.3, size=(8, 11, 3))
    g[..., 0] += np.arange(8)[:, None]
    g[..., 1] += np.arange(11)
    flat = g.reshape(-1, 3).tolist()
    s = F.interpolate_surface(g, 3, 2)
    gs = gfit.interpolate_surface(flat, 8, 11, 3, 2)
    np.testing.assert_allclose(s.control_points.reshape(-1, 3), gs.ctrlpts, atol=1e-9)
    np.testing.assert_allclose(s.knots_u, gs.knotvector_u, atol=1e-12)
    u, v = F._grid_params(g, "chord")
    np.testing.assert_allclose(s.evaluate_grid(u, v), g, atol=1e-12)
    a = F.approximate_surface(g, 2, 3, 5, 7, "centripetal")
    ga = gfit.approximate_surface(
        flat, 8, 11, 2, 3, ctrlpts_size_u=5, ctrlpts_size_v=7, centripetal=True
    )
    np.testing.assert_allclose(a.control_points.reshape(-1, 3), ga.ctrlpts, atol=1e-9)


@pytest.mark.parametrize("p", [2, 3, 4])
def test_end_derivatives(p: int) -> None:
    rng = np.random.default_rng(5)
    q = walk(rng, 20)
    d0, d1 = rng.normal(size=3) * 10, rng.normal(size=3) * 10
    u = F.parameters(q)
    for kw in ({"start_derivative": d0}, {"end_derivative": d1},
               {"start_derivative": d0, "end_derivative": d1}):  # fmt: skip
        c = F.interpolate_curve(q, p, **kw)
        assert c.n_control == len(q) + len(kw)
        np.testing.assert_allclose(c.evaluate(u), q, atol=1e-12)
        d = c.derivatives([0.0, 1.0], 1)[1]
        if "start_derivative" in kw:
            np.testing.assert_allclose(d[0], d0, atol=1e-10)
        if "end_derivative" in kw:
            np.testing.assert_allclose(d[1], d1, atol=1e-10)


def test_cubic_end_derivatives_on_a_circle() -> None:
    """Tangent-end interpolation of a sampled circle is close to the circle (analytic)."""
    t = np.linspace(0.0, np.pi, 25)
    q = np.stack([np.cos(t), np.sin(t)], -1)
    length = np.linalg.norm(np.diff(q, axis=0), axis=1).sum()
    c = F.interpolate_curve(q, 3, start_derivative=[0, length], end_derivative=[0, -length])
    pts = c.evaluate(np.linspace(0, 1, 1001))
    assert np.abs(np.linalg.norm(pts, axis=1) - 1.0).max() < 1e-5


def test_uniform_parameters_and_large_input() -> None:
    q = walk(np.random.default_rng(6), 20000)
    assert np.allclose(F.parameters(q, "uniform"), np.linspace(0, 1, 20000))
    for kind in ("uniform", "chord"):
        c = F.interpolate_curve(q, 3, kind)
        at = basis_matrix(3, c.knots, F.parameters(q, kind), sparse=True) @ c.control_points
        np.testing.assert_allclose(at, q, rtol=0, atol=1e-9)


def test_fit_curve_meets_tolerance_with_few_points() -> None:
    t = np.linspace(0, 2 * np.pi, 2000)
    q = np.stack([np.cos(t), np.sin(t), 0.1 * t], -1)
    for tol in (1e-2, 1e-4, 1e-6):
        c = F.fit_curve(q, 3, tol=tol)
        err = np.linalg.norm(c.evaluate(F.parameters(q)) - q, axis=1).max()
        assert err <= tol
        assert c.n_control < 200  # a smooth helix needs few control points
        if c.n_control > 4:  # one fewer does not meet the tolerance (bisection)
            fewer = F.approximate_curve(q, 3, c.n_control - 1)
            assert np.linalg.norm(fewer.evaluate(F.parameters(q)) - q, axis=1).max() > tol
    noisy = walk(np.random.default_rng(7), 300)
    c = F.fit_curve(noisy, 3, tol=1e-9)  # only interpolation meets this
    assert c.n_control == 300


@pytest.mark.parametrize(
    "points,kw,msg",
    [
        ([[0, 0], [1, 1], [2, 0]], {"degree": 3}, "at least 4 points"),
        ([[0, 0], [1, 1], [1, 1], [2, 0], [3, 3]], {}, "repeated consecutive"),
        ([[0, 0], [1, np.nan], [2, 0], [3, 3]], {}, "non-finite"),
        ([[0, 0], [1, 1], [2, 0], [3, 3]], {"parametrization": "arc"}, "parametrization"),
    ],
)
def test_bad_input(points: list, kw: dict, msg: str) -> None:
    with pytest.raises(EnvshadeError, match=msg):
        F.interpolate_curve(np.array(points, dtype=float), **kw)


def test_bad_counts_and_tolerance() -> None:
    q = walk(np.random.default_rng(8), 10)
    with pytest.raises(EnvshadeError, match="tol"):
        F.fit_curve(q, tol=0.0)
    with pytest.raises(EnvshadeError, match="n_control"):
        F.approximate_curve(q, 3, 3)
    with pytest.raises(EnvshadeError, match="n_control"):
        F.approximate_curve(q, 3, 11)
    with pytest.raises(EnvshadeError, match="grid"):
        F.interpolate_surface(q)
