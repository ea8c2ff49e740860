"""Bézier decomposition (blossoms, A5.6's result) of curves and surfaces."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.geom.bezier import rational_bezier_curve, rational_bezier_patch_grid
from envshade.geom.nurbs import NurbsCurve, NurbsSurface, refine_knots_rows
from envshade.geom.nurbs_knots import _decompose_rows


def knots(rng: np.random.Generator, p: int, n: int) -> np.ndarray:
    inner = np.sort(rng.uniform(0.05, 0.95, n - p - 1))
    if p >= 2 and len(inner) >= 3:
        inner[2] = inner[1]  # a double knot
    return np.r_[np.zeros(p + 1), np.sort(inner), np.ones(p + 1)]


def by_refinement(p: int, kn: np.ndarray, pw: np.ndarray) -> np.ndarray:
    """A5.4 with every interior knot raised to multiplicity p: the segments in order."""
    brk, counts = np.unique(kn, return_counts=True)
    x = np.repeat(brk[1:-1], np.maximum(p - counts[1:-1], 0))
    _, qw = refine_knots_rows(p, kn, pw, x)
    return qw[np.arange(len(brk) - 1)[:, None] * p + np.arange(p + 1)]


@pytest.mark.parametrize("p", [1, 2, 3, 4, 6])
def test_curve_segments_match_refinement_and_curve(p: int) -> None:
    rng = np.random.default_rng(p)
    n = p + 9
    c = NurbsCurve(p, knots(rng, p, n), rng.normal(size=(n, 3)), rng.uniform(0.5, 2.0, n))
    brk, seg = c.bezier_segments()
    np.testing.assert_allclose(seg, by_refinement(p, c.knots, c.homogeneous), atol=1e-13)
    t = np.linspace(0.0, 1.0, 17)
    for k in range(len(seg)):
        u = brk[k] + t * (brk[k + 1] - brk[k])
        np.testing.assert_allclose(rational_bezier_curve(seg[k], t), c.evaluate(u), atol=1e-12)


def test_surface_patches_match_the_surface() -> None:
    rng = np.random.default_rng(9)
    s = NurbsSurface(3, 2, knots(rng, 3, 8), knots(rng, 2, 7), rng.normal(size=(8, 7, 3)),
                     rng.uniform(0.5, 2.0, (8, 7)))  # fmt: skip
    bu, bv, pat = s.bezier_patches()
    assert pat.shape == (len(bu) - 1, len(bv) - 1, 4, 3, 4)
    t = np.linspace(0.0, 1.0, 6)
    for i in range(len(bu) - 1):
        for j in range(len(bv) - 1):
            us = bu[i] + t * (bu[i + 1] - bu[i])
            vs = bv[j] + t * (bv[j + 1] - bv[j])
            np.testing.assert_allclose(rational_bezier_patch_grid(pat[i, j], t, t),
                                       s.evaluate_grid(us, vs), atol=1e-12)  # fmt: skip


def test_many_segments_at_once() -> None:
    """20,000 segments: one vectorised pass (A5.4 would loop over 40,000 insertions)."""
    rng = np.random.default_rng(10)
    n = 20_003
    kn = np.r_[np.zeros(4), np.sort(rng.uniform(0, 1, n - 4)), np.ones(4)]
    pw = rng.normal(size=(n, 4))
    brk, seg = _decompose_rows(3, kn, pw)
    assert seg.shape == (n - 3, 4, 4)
    # neighbouring segments share their end points (C0 joins of the decomposition)
    np.testing.assert_allclose(seg[1:, 0], seg[:-1, -1], atol=1e-9)
    np.testing.assert_allclose(seg[:50], by_refinement(3, kn, pw)[:50], atol=1e-9)
