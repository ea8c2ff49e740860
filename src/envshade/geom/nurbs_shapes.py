"""Exact NURBS shapes: conics, quadrics, the torus, revolutions, extrusions, ruled surfaces.

Circles and arcs are rational quadratics with at most 90-degree pieces (Piegl & Tiller A7.1):
end points on the circle, middle points at the tangents' crossing with weight cos(dtheta / 2),
so every point is on the circle to rounding. Surfaces of revolution rotate the profile's control
polygon by the arc's control structure (P&T A8.1), so spheres, cylinders, cones and tori are
exact too. Orientation: for the closed shapes (sphere, torus, cylinder side, cone side) the
normal S_u x S_v points outward; u runs around the axis (counter-clockwise about +axis, the
right-hand rule), v along the profile.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import EnvshadeError
from .nurbs import NurbsCurve, NurbsSurface, refine_knots_rows

__all__ = [
    "arc_structure",
    "nurbs_arc",
    "nurbs_circle",
    "nurbs_ellipse",
    "nurbs_line",
    "revolve",
    "nurbs_sphere",
    "nurbs_cylinder",
    "nurbs_cone",
    "nurbs_torus",
    "extrude",
    "ruled_surface",
    "bilinear_surface",
    "make_compatible",
    "teapot_nurbs",
]

F64 = NDArray[np.float64]


def arc_structure(theta0: float, theta1: float) -> tuple[F64, F64, F64]:
    """The unit arc from theta0 to theta1 (radians, counter-clockwise) as in A7.1.

    Returns (knots (2 n + 4,), 2-D control coefficients (2 n + 1, 2), weights (2 n + 1,))
    with n = ceil((theta1 - theta0) / (pi / 2)) pieces; the curve is
    sum N_i w_i (c_i, s_i) / sum N_i w_i, a point (cos t, sin t) exactly.
    """
    dth = float(theta1) - float(theta0)
    if not 0.0 < dth <= 2.0 * np.pi + 1e-12:
        raise EnvshadeError(f"arc: angle span {dth:g} must lie in (0, 2 pi]")
    n = max(1, int(np.ceil(dth / (0.5 * np.pi) - 1e-9)))
    d = dth / n
    w1 = np.cos(0.5 * d)
    ang = theta0 + 0.5 * d * np.arange(2 * n + 1)
    rad = np.where(np.arange(2 * n + 1) % 2 == 1, 1.0 / w1, 1.0)
    coef = np.stack([rad * np.cos(ang), rad * np.sin(ang)], -1)
    # Snap the end points of each piece to exact axis values where the angle is a multiple of
    # pi/2, so the full circle's points are symmetric.
    coef = np.where(np.abs(coef) < 1e-15, 0.0, coef)
    wts = np.where(np.arange(2 * n + 1) % 2 == 1, w1, 1.0)
    inner = np.repeat(np.arange(1, n) / n, 2)
    knots = np.concatenate([[0.0, 0.0, 0.0], inner, [1.0, 1.0, 1.0]])
    return knots, coef, wts


def _frame(
    center: ArrayLike, xaxis: ArrayLike | None, yaxis: ArrayLike | None
) -> tuple[F64, F64, F64]:
    c = np.asarray(center, dtype=np.float64)
    d = len(c)
    x = np.eye(d)[0] if xaxis is None else np.asarray(xaxis, dtype=np.float64)
    y = np.eye(d)[1] if yaxis is None else np.asarray(yaxis, dtype=np.float64)
    x = x / np.linalg.norm(x)
    y = y - (y @ x) * x
    y = y / np.linalg.norm(y)
    return c, x, y


def nurbs_arc(
    radius: float = 1.0,
    theta0: float = 0.0,
    theta1: float = 0.5 * np.pi,
    center: ArrayLike = (0.0, 0.0, 0.0),
    xaxis: ArrayLike | None = None,
    yaxis: ArrayLike | None = None,
) -> NurbsCurve:
    """Circular arc C(t) = center + r (cos a X + sin a Y), a from theta0 to theta1 (A7.1).

    center gives the dimension (2 or 3); X, Y default to the first two axes.
    """
    if radius <= 0:
        raise EnvshadeError(f"arc: radius must be positive, got {radius:g}")
    c, x, y = _frame(center, xaxis, yaxis)
    kn, coef, w = arc_structure(theta0, theta1)
    pts = c + radius * (coef[:, :1] * x + coef[:, 1:] * y)
    return NurbsCurve(2, kn, pts, w)


def nurbs_circle(
    radius: float = 1.0,
    center: ArrayLike = (0.0, 0.0, 0.0),
    xaxis: ArrayLike | None = None,
    yaxis: ArrayLike | None = None,
) -> NurbsCurve:
    """Full circle: 9 control points, 4 rational quadratic quarter arcs (weights 1, sqrt(2)/2)."""
    return nurbs_arc(radius, 0.0, 2.0 * np.pi, center, xaxis, yaxis)


def nurbs_ellipse(
    a: float,
    b: float,
    center: ArrayLike = (0.0, 0.0, 0.0),
    xaxis: ArrayLike | None = None,
    yaxis: ArrayLike | None = None,
) -> NurbsCurve:
    """Ellipse with semi-axes a (along X) and b (along Y): the circle scaled affinely."""
    if a <= 0 or b <= 0:
        raise EnvshadeError(f"ellipse: semi-axes must be positive, got {a:g}, {b:g}")
    c, x, y = _frame(center, xaxis, yaxis)
    kn, coef, w = arc_structure(0.0, 2.0 * np.pi)
    pts = c + a * coef[:, :1] * x + b * coef[:, 1:] * y
    return NurbsCurve(2, kn, pts, w)


def nurbs_line(p0: ArrayLike, p1: ArrayLike) -> NurbsCurve:
    """The segment from p0 to p1 as a degree-1 curve on [0, 1]."""
    return NurbsCurve(1, [0.0, 0.0, 1.0, 1.0], np.stack([np.asarray(p0), np.asarray(p1)]))


def revolve(
    profile: NurbsCurve,
    axis_point: ArrayLike = (0.0, 0.0, 0.0),
    axis_dir: ArrayLike = (0.0, 1.0, 0.0),
    theta0: float = 0.0,
    theta1: float = 2.0 * np.pi,
) -> NurbsSurface:
    """Surface of revolution of a 3-D profile curve about an axis (Piegl & Tiller A8.1).

    S(u, v): u in [0, 1] sweeps the angle theta0..theta1 counter-clockwise about axis_dir,
    v follows the profile. Each profile control point P_j (weight w_j) is rotated by the arc's
    control structure: Q_ij = O_j + r_j (c_i X_j + s_i Y_j), weight w_j * wa_i, where O_j is
    its foot on the axis, r_j its distance, X_j its unit direction and Y_j = axis x X_j.
    """
    if profile.dim != 3:
        raise EnvshadeError(f"revolve: the profile must be a 3-D curve, got dim {profile.dim}")
    s = np.asarray(axis_point, dtype=np.float64)
    a = np.asarray(axis_dir, dtype=np.float64)
    a = a / np.linalg.norm(a)
    kn, coef, wa = arc_structure(theta0, theta1)
    p = profile.control_points
    o = s + ((p - s) @ a)[:, None] * a
    x = p - o
    r = np.linalg.norm(x, axis=1)
    xh = np.divide(x, r[:, None], out=np.zeros_like(x), where=r[:, None] > 0)
    yh = np.cross(a, xh)
    cp = o[None] + r[None, :, None] * (
        coef[:, 0, None, None] * xh[None] + coef[:, 1, None, None] * yh[None]
    )
    w = wa[:, None] * profile.weights[None, :]
    return NurbsSurface(2, profile.degree, kn, profile.knots, cp, w)


def nurbs_sphere(radius: float = 1.0, center: ArrayLike = (0.0, 0.0, 0.0)) -> NurbsSurface:
    """Sphere about +Y: a semicircle (south to north pole) revolved; 9 x 5 control points."""
    c = np.asarray(center, dtype=np.float64)
    prof = nurbs_arc(radius, -0.5 * np.pi, 0.5 * np.pi, c)
    return revolve(prof, c, (0.0, 1.0, 0.0))


def nurbs_cylinder(
    radius: float = 1.0, height: float = 1.0, center: ArrayLike = (0.0, 0.0, 0.0)
) -> NurbsSurface:
    """Open cylinder about +Y from the base centre ``center`` up by ``height`` (side only)."""
    c = np.asarray(center, dtype=np.float64)
    prof = nurbs_line(c + [radius, 0.0, 0.0], c + [radius, height, 0.0])
    return revolve(prof, c, (0.0, 1.0, 0.0))


def nurbs_cone(
    radius: float = 1.0, height: float = 1.0, center: ArrayLike = (0.0, 0.0, 0.0)
) -> NurbsSurface:
    """Cone about +Y: base circle of ``radius`` at ``center``, apex ``height`` above (side)."""
    c = np.asarray(center, dtype=np.float64)
    prof = nurbs_line(c + [radius, 0.0, 0.0], c + [0.0, height, 0.0])
    return revolve(prof, c, (0.0, 1.0, 0.0))


def nurbs_torus(
    major: float = 1.0, minor: float = 0.25, center: ArrayLike = (0.0, 0.0, 0.0)
) -> NurbsSurface:
    """Torus about +Y: the circle of radius ``minor`` centred ``major`` along +X, revolved.

    Points satisfy (sqrt(x^2 + z^2) - R)^2 + y^2 = r^2 (relative to ``center``).
    """
    if not 0 < minor < major:
        raise EnvshadeError(f"torus: need 0 < minor < major, got {minor:g}, {major:g}")
    c = np.asarray(center, dtype=np.float64)
    prof = nurbs_circle(minor, c + [major, 0.0, 0.0], (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    return revolve(prof, c, (0.0, 1.0, 0.0))


def extrude(curve: NurbsCurve, direction: ArrayLike) -> NurbsSurface:
    """Extrusion S(u, v) = C(u) + v d, v in [0, 1] (degree 1 in v)."""
    d = np.asarray(direction, dtype=np.float64)
    cp = np.stack([curve.control_points, curve.control_points + d], axis=1)
    w = np.stack([curve.weights, curve.weights], axis=1) if curve.is_rational else None
    return NurbsSurface(curve.degree, 1, curve.knots, [0.0, 0.0, 1.0, 1.0], cp, w)


def make_compatible(c1: NurbsCurve, c2: NurbsCurve) -> tuple[NurbsCurve, NurbsCurve]:
    """Same degree (A5.9) and same knot vector (A5.4) on [0, 1] for two curves, shapes unchanged."""
    a = c1.reparametrize(0.0, 1.0)
    b = c2.reparametrize(0.0, 1.0)
    p = max(a.degree, b.degree)
    a = a.elevate(p - a.degree) if a.degree < p else a
    b = b.elevate(p - b.degree) if b.degree < p else b

    def missing(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        vals, cx = np.unique(x, return_counts=True)
        out = []
        for val, cnt in zip(*np.unique(y, return_counts=True), strict=True):
            have = cx[np.searchsorted(vals, val)] if np.isin(val, vals) else 0
            out.extend([val] * max(0, int(cnt) - int(have)))
        return np.asarray(out, dtype=np.float64)

    ka, pa = refine_knots_rows(p, a.knots, a.homogeneous, missing(a.knots, b.knots))
    kb, pb = refine_knots_rows(p, b.knots, b.homogeneous, missing(b.knots, a.knots))
    rat = a.is_rational or b.is_rational
    return (
        NurbsCurve.from_homogeneous(p, ka, pa, rat),
        NurbsCurve.from_homogeneous(p, kb, pb, rat),
    )


def ruled_surface(c1: NurbsCurve, c2: NurbsCurve) -> NurbsSurface:
    """Ruled surface S(u, v) = (1 - v) C1(u) + v C2(u) (after making the curves compatible)."""
    a, b = make_compatible(c1, c2)
    pw = np.stack([a.homogeneous, b.homogeneous], axis=1)
    return NurbsSurface.from_homogeneous(
        a.degree, 1, a.knots, [0.0, 0.0, 1.0, 1.0], pw, a.is_rational
    )


def bilinear_surface(
    p00: ArrayLike, p10: ArrayLike, p01: ArrayLike, p11: ArrayLike
) -> NurbsSurface:
    """The bilinear patch through four corners, S(0,0)=p00, S(1,0)=p10, S(0,1)=p01, S(1,1)=p11."""
    cp = np.array([[p00, p01], [p10, p11]], dtype=np.float64)
    return NurbsSurface(1, 1, [0.0, 0.0, 1.0, 1.0], [0.0, 0.0, 1.0, 1.0], cp)


def teapot_nurbs() -> list[NurbsSurface]:
    """The 32 teapot patches (Y-up, outward) as bicubic NURBS surfaces on [0, 1]^2."""
    from .teapot import teapot_patches

    kn = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0]
    return [NurbsSurface(3, 3, kn, kn, c) for c in teapot_patches()]
