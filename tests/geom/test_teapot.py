from __future__ import annotations

import numpy as np

from envshade.geom import TEAPOT_GROUPS, teapot, teapot_patches
from envshade.geom.teapot import teapot_control_points


def test_teapot_has_32_patches_from_306_points_y_up() -> None:
    idx, pts = teapot_control_points()
    assert idx.shape == (32, 16) and pts.shape == (306, 3)
    patches = teapot_patches()
    assert patches.shape == (32, 4, 4, 3)
    # Y-up: the lid knob is the highest point (3.15), the bottom rests on y = 0.
    assert np.isclose(pts[:, 1].max(), 3.15) and np.isclose(pts[:, 1].min(), 0.0)
    assert sum(len(r) for r in TEAPOT_GROUPS.values()) == 32


def test_teapot_normals_are_finite_unit_and_outward() -> None:
    m = teapot(12)
    n = m.normals
    assert n is not None
    assert np.all(np.isfinite(n))
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    # Body: away from the vertical axis through the centroid.
    v = m.vertices
    body = (v[:, 1] > 0.6) & (v[:, 1] < 2.2) & (np.abs(v[:, 0]) < 1.45)
    radial = v[body] - [0.0, 0.0, 0.0]
    radial[:, 1] = 0.0
    assert body.sum() > 200
    assert np.all(np.einsum("ij,ij->i", n[body], radial) > 0)
    # The degenerate corners: lid knob top and bottom centre.
    top = np.argmax(v[:, 1])
    bottom = np.argmin(np.linalg.norm(v, axis=1))
    assert np.allclose(v[top], [0, 3.15, 0]) and np.allclose(n[top], [0, 1, 0], atol=1e-9)
    assert np.allclose(v[bottom], 0) and np.allclose(n[bottom], [0, -1, 0], atol=1e-9)


def test_teapot_triangles_wind_with_normals() -> None:
    m = teapot(8)
    tri = m.triangles()
    p = m.vertices[tri]
    fn = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(np.einsum("ij,ij->i", fn, m.normals[tri].mean(1)) > 0)  # type: ignore[index]
    assert np.all(np.linalg.norm(fn, axis=1) > 0)  # no degenerate triangles survive welding
