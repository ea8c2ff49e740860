"""Exact shapes: circles, spheres, tori, revolutions; rational Bézier arcs and subdivision."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom.bezier import (
    bernstein_matrix,
    bezier_curve,
    bezier_elevate,
    bezier_patch_grid,
    circular_arc_bezier,
    de_casteljau,
    from_homogeneous,
    rational_bezier_curve,
    to_homogeneous,
)
from envshade.geom.nurbs import NurbsCurve
from envshade.geom.nurbs_shapes import (
    bilinear_surface,
    extrude,
    nurbs_arc,
    nurbs_circle,
    nurbs_cone,
    nurbs_cylinder,
    nurbs_ellipse,
    nurbs_line,
    nurbs_sphere,
    nurbs_torus,
    revolve,
    ruled_surface,
    teapot_nurbs,
)
from envshade.geom.teapot import teapot_patches

T = np.linspace(0.0, 1.0, 20001)
G = np.linspace(0.0, 1.0, 301)


def test_quarter_circle_rational_bezier_is_exact() -> None:
    cw = circular_arc_bezier(0.5 * np.pi)
    np.testing.assert_allclose(cw[:, 2], [1.0, np.sqrt(0.5), 1.0], atol=1e-16)
    p = rational_bezier_curve(cw, T)
    assert np.abs(np.hypot(p[:, 0], p[:, 1]) - 1.0).max() < 1e-15
    # The derivative is tangent to the circle and the speed matches the angle's rate.
    d = rational_bezier_curve(cw, T, 1)
    assert np.abs(np.einsum("nx,nx->n", p, d)).max() < 1e-13
    for theta in (0.3, 1.0, 2.5):
        arc = rational_bezier_curve(circular_arc_bezier(theta, 2.0, 0.4), T)
        assert np.abs(np.hypot(arc[:, 0], arc[:, 1]) - 2.0).max() < 1e-14
        ang = np.arctan2(arc[[0, -1], 1], arc[[0, -1], 0])
        np.testing.assert_allclose(ang, [0.4, 0.4 + theta], atol=1e-14)


def test_de_casteljau_split_and_elevation() -> None:
    rng = np.random.default_rng(0)
    c = to_homogeneous(rng.normal(size=(5, 3)), rng.uniform(0.5, 2, 5))
    left, right = de_casteljau(c, 0.3)
    t = np.linspace(0, 1, 51)
    full = rational_bezier_curve(c, t)
    np.testing.assert_allclose(
        rational_bezier_curve(left, t), rational_bezier_curve(c, 0.3 * t), atol=1e-13
    )
    np.testing.assert_allclose(
        rational_bezier_curve(right, t), rational_bezier_curve(c, 0.3 + 0.7 * t), atol=1e-13
    )
    np.testing.assert_allclose(rational_bezier_curve(bezier_elevate(c, 2), t), full, atol=1e-13)
    # Patches: split along u (axis -3) and many curves at once.
    net = rng.normal(size=(4, 3, 3))
    a, b = de_casteljau(net, 0.5, axis=-3)
    np.testing.assert_allclose(
        bezier_patch_grid(a, t, t), bezier_patch_grid(net, 0.5 * t, t), atol=1e-13
    )
    many = rng.normal(size=(6, 4, 2))
    lm, _ = de_casteljau(many, 0.25)
    for k in range(6):
        np.testing.assert_allclose(
            bezier_curve(lm[k], t), bezier_curve(many[k], 0.25 * t), atol=1e-13
        )


def test_bernstein_partition_and_rational_derivatives() -> None:
    t = np.linspace(0, 1, 33)
    np.testing.assert_allclose(bernstein_matrix(6, t).sum(axis=1), 1.0, atol=1e-14)
    c = circular_arc_bezier(1.2)
    h = 1e-6
    fd = (rational_bezier_curve(c, t[1:-1] + h) - rational_bezier_curve(c, t[1:-1] - h)) / (2 * h)
    np.testing.assert_allclose(rational_bezier_curve(c, t[1:-1], 1), fd, atol=1e-7)
    np.testing.assert_allclose(from_homogeneous(to_homogeneous(c[:, :2], c[:, 2])), c[:, :2])


def test_circle_arc_ellipse_are_exact() -> None:
    c = nurbs_circle()
    assert c.n_control == 9 and c.degree == 2
    p = c.evaluate(T)
    assert np.abs(np.linalg.norm(p, axis=1) - 1.0).max() < 1e-14
    assert np.abs(p[:, 2]).max() == 0.0
    np.testing.assert_allclose(p[0], p[-1], atol=1e-15)
    for th0, th1 in ((0.2, 1.0), (0.0, 3.0), (-1.0, 4.5)):
        a = nurbs_arc(2.5, th0, th1, center=(1.0, -2.0))
        q = a.evaluate(T) - [1.0, -2.0]
        assert np.abs(np.linalg.norm(q, axis=1) - 2.5).max() < 1e-14
        ang = np.unwrap(np.arctan2(q[:, 1], q[:, 0]))
        assert np.all(np.diff(ang) > 0)
        np.testing.assert_allclose(ang[[0, -1]], [th0, th1], atol=1e-13)
    e = nurbs_ellipse(3.0, 1.5).evaluate(T)
    assert np.abs((e[:, 0] / 3.0) ** 2 + (e[:, 1] / 1.5) ** 2 - 1).max() < 1e-14
    with pytest.raises(EnvshadeError, match="radius"):
        nurbs_arc(-1.0)


def test_sphere_is_exact_and_outward() -> None:
    s = nurbs_sphere()
    p = s.evaluate_grid(G, G)
    assert np.abs(np.linalg.norm(p, axis=-1) - 1.0).max() < 1e-14
    rng = np.random.default_rng(1)
    u, v = rng.uniform(0, 1, 500), rng.uniform(0, 1, 500)
    u[:2], v[:2] = 0.3, (0.0, 1.0)  # the poles
    n = s.normals(u, v)
    np.testing.assert_allclose(n, s.evaluate(u, v), atol=1e-9)
    s2 = nurbs_sphere(2.0, (1.0, 2.0, 3.0))
    q = s2.evaluate_grid(G, G) - [1.0, 2.0, 3.0]
    assert np.abs(np.linalg.norm(q, axis=-1) - 2.0).max() < 1e-14


def test_torus_satisfies_its_implicit_equation() -> None:
    big, small = 2.0, 0.5
    p = nurbs_torus(big, small).evaluate_grid(G, G)
    r = np.hypot(p[..., 0], p[..., 2])
    assert np.abs((r - big) ** 2 + p[..., 1] ** 2 - small**2).max() < 1e-14
    # Quartic form too: (x^2+y^2+z^2+R^2-r^2)^2 = 4 R^2 (x^2+z^2)
    s2 = (p**2).sum(-1)
    assert np.abs((s2 + big**2 - small**2) ** 2 - 4 * big**2 * r**2).max() < 1e-12


def test_cylinder_cone_revolution_extrusion_ruled_bilinear() -> None:
    cyl = nurbs_cylinder(0.5, 2.0).evaluate_grid(G, G)
    assert np.abs(np.hypot(cyl[..., 0], cyl[..., 2]) - 0.5).max() < 1e-15
    assert cyl[..., 1].min() == 0.0 and cyl[..., 1].max() == 2.0
    cone = nurbs_cone(1.0, 2.0).evaluate_grid(G, G)
    np.testing.assert_allclose(
        np.hypot(cone[..., 0], cone[..., 2]), 1.0 - cone[..., 1] / 2, atol=1e-15
    )
    # Revolve a random cubic profile: every point keeps its distance to the axis and height.
    rng = np.random.default_rng(2)
    prof = NurbsCurve(
        3, [0, 0, 0, 0, 0.5, 1, 1, 1, 1], rng.uniform(0.2, 1.0, (5, 3)), rng.uniform(0.5, 2, 5)
    )
    srf = revolve(prof, theta1=1.5 * np.pi)
    pts = srf.evaluate_grid(G, G)
    pp = prof.evaluate(G)
    np.testing.assert_allclose(
        np.hypot(pts[..., 0], pts[..., 2]),
        np.broadcast_to(np.hypot(pp[:, 0], pp[:, 2]), pts.shape[:2]),
        atol=1e-14,
    )
    np.testing.assert_allclose(pts[..., 1], np.broadcast_to(pp[:, 1], pts.shape[:2]), atol=1e-14)
    np.testing.assert_allclose(pts[0], pp, atol=1e-14)
    # Extrusion and ruled surfaces.
    circ = nurbs_circle(1.0)
    ex = extrude(circ, (0.0, 0.0, 3.0)).evaluate_grid(G, G)
    np.testing.assert_allclose(ex[..., 2], 3.0 * np.broadcast_to(G, ex.shape[:2]), atol=1e-14)
    line = nurbs_line((-1.0, 0.0, 1.0), (1.0, 0.0, 1.0))
    rs = ruled_surface(circ, line)
    e = rs.evaluate_grid(G, np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(e[:, 0], circ.evaluate(G), atol=1e-14)
    np.testing.assert_allclose(e[:, 2], line.evaluate(G), atol=1e-14)
    # Rulings are straight: the middle point lies on the segment between the two curves.
    cr = np.cross(e[:, 1] - e[:, 0], e[:, 2] - e[:, 0])
    assert np.abs(cr).max() < 1e-14
    bl = bilinear_surface((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 1))
    np.testing.assert_allclose(bl.evaluate([0.5], [0.5]), [[0.5, 0.5, 0.25]])


def test_teapot_as_nurbs_matches_the_bezier_patches() -> None:
    srfs = teapot_nurbs()
    pat = teapot_patches()
    assert len(srfs) == 32
    t = np.linspace(0, 1, 9)
    ref = bezier_patch_grid(pat, t, t)
    got = np.stack([s.evaluate_grid(t, t) for s in srfs])
    np.testing.assert_allclose(got, ref, atol=1e-13)
