"""Knot removal (A5.8) on curves and surfaces: round trips, geomdl, the tolerance bound."""

from __future__ import annotations

import numpy as np
import pytest
from geomdl import NURBS, BSpline, operations

from envshade.errors import EnvshadeError
from envshade.geom.nurbs import NurbsCurve, NurbsSurface


def knots(rng: np.random.Generator, p: int, n: int) -> np.ndarray:
    return np.r_[np.zeros(p + 1), np.sort(rng.uniform(0.05, 0.95, n - p - 1)), np.ones(p + 1)]


def curve(rng: np.random.Generator, p: int, rational: bool, n: int = 9) -> NurbsCurve:
    w = rng.uniform(0.5, 2.0, n) if rational else None
    return NurbsCurve(p, knots(rng, p, n), rng.normal(size=(n, 3)), w)


@pytest.mark.parametrize("p", [1, 2, 3, 5])
@pytest.mark.parametrize("rational", [False, True])
def test_inserted_knot_round_trip(p: int, rational: bool) -> None:
    rng = np.random.default_rng(p + 10 * rational)
    c = curve(rng, p, rational)
    for times in range(1, p + 1):
        for u in (0.5, float(c.knots[p + 2])):  # a new knot, and an existing one
            ci = c.insert_knot(u, min(times, p - int(np.sum(c.knots == u))))
            added = ci.n_control - c.n_control
            if added == 0:
                continue
            back, removed = ci.remove_knot(u, added)
            assert removed == added
            np.testing.assert_array_equal(back.knots, c.knots)
            np.testing.assert_allclose(back.homogeneous, c.homogeneous, rtol=0, atol=1e-12)


def _geomdl_remove(c: NurbsCurve, u: float, times: int) -> np.ndarray:
    g = NURBS.Curve() if c.is_rational else BSpline.Curve()
    g.degree = c.degree
    if c.is_rational:
        g.ctrlptsw = c.homogeneous.tolist()
    else:
        g.ctrlpts = c.control_points.tolist()
    g.knotvector = c.knots.tolist()
    operations.remove_knot(g, [u], [times])
    return np.array(g.ctrlptsw if c.is_rational else g.ctrlpts)


@pytest.mark.parametrize(("p", "times"), [(1, 1), (2, 2)])
@pytest.mark.parametrize("rational", [False, True])
def test_matches_geomdl_where_it_is_right(p: int, times: int, rational: bool) -> None:
    """geomdl 5.x agrees for degree 1 and for a knot of multiplicity p (its inner loop runs
    one step too far, ``j - i >= t``, which only matters when more than one control point is
    rebuilt); elsewhere the round trip above is the oracle."""
    rng = np.random.default_rng(3 + p)
    c = curve(rng, p, rational)
    ci = c.insert_knot(0.5, times)
    ours, removed = ci.remove_knot(0.5, times)
    assert removed == times
    ref = _geomdl_remove(ci, 0.5, times)
    np.testing.assert_allclose(ours.homogeneous if rational else ours.control_points, ref,
                               atol=1e-12)  # fmt: skip


def test_geomdl_is_wrong_for_cubics() -> None:
    """The documented disagreement: geomdl's result for a cubic is not the original curve."""
    rng = np.random.default_rng(4)
    c = curve(rng, 3, False)
    ci = c.insert_knot(0.5)
    assert np.abs(_geomdl_remove(ci, 0.5, 1) - c.control_points).max() > 1e-3
    np.testing.assert_allclose(ci.remove_knot(0.5)[0].control_points, c.control_points,
                               atol=1e-12)  # fmt: skip


@pytest.mark.parametrize("rational", [False, True])
def test_shape_within_tolerance(rational: bool) -> None:
    rng = np.random.default_rng(5)
    u = np.linspace(0, 1, 2001)
    big = 0
    for p in (2, 3, 4):
        c = curve(rng, p, rational, 14)
        for tol in (1e-9, 0.03, 0.3, 30.0):
            for k in np.unique(c.knots[p + 1 : -p - 1]):
                r, removed = c.remove_knot(float(k), p, tol)
                dev = np.linalg.norm(r.evaluate(u) - c.evaluate(u), axis=1).max()
                assert dev <= tol * (1 + 1e-9)
                assert r.n_control == c.n_control - removed
                if tol == 1e-9:
                    assert removed == 0  # a random curve's knots are all needed
                big += removed if tol == 30.0 else 0
    assert big > 0  # a large tolerance does remove knots


@pytest.mark.parametrize("direction", ["u", "v"])
def test_surface_both_directions(direction: str) -> None:
    rng = np.random.default_rng(6)
    s = NurbsSurface(3, 2, knots(rng, 3, 7), knots(rng, 2, 6), rng.normal(size=(7, 6, 3)),
                     rng.uniform(0.5, 2.0, (7, 6)))  # fmt: skip
    si = s.insert_knot(0.5, 2, direction)
    back, removed = si.remove_knot(0.5, 2, direction=direction)
    assert removed == 2
    np.testing.assert_allclose(back.homogeneous, s.homogeneous, atol=1e-12)
    g = np.linspace(0, 1, 41)
    kn = s.knots_u if direction == "u" else s.knots_v
    deg = 3 if direction == "u" else 2
    for tol in (1e-9, 0.2):
        r, removed = s.remove_knot(float(kn[deg + 1]), 1, tol, direction)
        dev = np.linalg.norm(r.evaluate_grid(g, g) - s.evaluate_grid(g, g), axis=-1).max()
        assert dev <= tol * (1 + 1e-9)
        assert removed == (0 if tol < 1e-6 else removed)


def test_bad_removals() -> None:
    c = curve(np.random.default_rng(7), 3, False)
    with pytest.raises(EnvshadeError, match="not in the knot vector"):
        c.remove_knot(0.123456)
    with pytest.raises(EnvshadeError, match="end knot"):
        c.remove_knot(0.0)
    with pytest.raises(EnvshadeError, match="tol"):
        c.remove_knot(float(c.knots[4]), 1, -1.0)
    with pytest.raises(EnvshadeError, match="times"):
        c.remove_knot(float(c.knots[4]), 0)
