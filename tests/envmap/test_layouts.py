"""Layouts: direction <-> texel identity, solid angles, the OpenGL cube table, arrangements."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from envshade.envmap import (
    CUBE_ARRANGEMENTS,
    LAYOUTS,
    cube_direction,
    cube_lookup,
    cube_solid_angles,
    cube_texel_directions,
    pack_cube,
    unpack_cube,
)


def _arranged(name: str, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An arrangement image's texel directions, validity and solid angles (0 off the faces)."""
    d = pack_cube(cube_texel_directions(n), name)
    ok = pack_cube(np.ones((6, n, n, 1), bool), name)[..., 0]
    w = pack_cube(cube_solid_angles(n)[..., None], name)[..., 0]
    return d, ok, w


EXACT = ("latlong", "cube")


@pytest.mark.parametrize("name", list(LAYOUTS))
@pytest.mark.parametrize("size", [8, 33, 64])
def test_texel_direction_identity_and_solid_angles(name: str, size: int) -> None:
    geo = LAYOUTS[name]
    shape = geo.shape(size)
    d = geo.texel_directions(shape)
    ok = geo.valid(shape)
    assert np.allclose(np.linalg.norm(d, axis=-1), 1.0)
    p, x, y = geo.dir_to_texel(d, shape)
    pc, xc, yc = geo.centres(shape)
    # direction -> texel -> direction: lands on the same texel centre
    assert np.array_equal(p[ok], pc[ok])
    assert np.allclose(x[ok], xc[ok], atol=1e-7) and np.allclose(y[ok], yc[ok], atol=1e-7)
    d2, ok2 = geo.texel_to_dir(p, x, y, shape)
    assert np.allclose(d2[ok], d[ok], atol=1e-9) and ok2[ok].all()
    w = geo.solid_angles(shape)
    assert (w >= 0).all() and (w[~ok] == 0).all()
    tol = 1e-6 if name in EXACT else (5e-3 if size < 16 else 1e-3)
    assert abs(w.sum() / (4 * np.pi) - 1) < tol, w.sum() / (4 * np.pi)


@pytest.mark.parametrize("name", [n for n in LAYOUTS if n not in EXACT])
def test_approximate_solid_angles_match_jacobian_integral(name: str) -> None:
    # Per texel, the stored solid angle agrees with a much finer integration of the Jacobian
    # for texels away from the rim.
    geo = LAYOUTS[name]
    shape = geo.shape(16)
    w = geo.solid_angles(shape)
    p, x, y = geo.centres(shape)
    k = 32
    off = (np.arange(k) + 0.5) / k - 0.5
    fine = sum(geo.jacobian(p, x + ox, y + oy, shape) for oy in off for ox in off) / k**2
    interior = geo.valid(shape) & (fine > 0)
    from scipy.ndimage import binary_erosion

    interior &= binary_erosion(geo.valid(shape), iterations=2)
    assert np.allclose(w[interior], fine[interior], rtol=2e-3)


@pytest.mark.parametrize("name", [n for n in LAYOUTS if LAYOUTS[n].mirrored])
@pytest.mark.parametrize("size", [15, 16, 417])
def test_mirrored_layouts_integrate_one_quadrant_and_are_symmetric(name: str, size: int) -> None:
    # Layouts marked ``mirrored`` integrate one quadrant and mirror it; integrating every
    # texel gives the same (also at the rim, and with odd sizes' shared middle lines). Their
    # solid angles are exactly symmetric under both flips (the symmetric plans rely on it),
    # and still sum to 4 pi.
    geo = LAYOUTS[name]
    shape = geo.shape(size)
    whole = copy.copy(geo)
    whole.mirrored = False
    for count in (False, True):
        np.testing.assert_allclose(
            geo._integrate(shape, None, 4, count=count),
            whole._integrate(shape, None, 4, count=count),
            rtol=1e-12,
            atol=1e-18,
        )
    w = geo.solid_angles(shape)
    assert np.array_equal(w, w[:, ::-1]) and np.array_equal(w, w[:, :, ::-1])
    assert abs(w.sum() / (4 * np.pi) - 1) < 1e-3


def _spec_table_lookup(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Table 8.19 of the OpenGL 4.6 spec written out literally, one direction at a time."""
    faces, ss, ts = [], [], []
    for rx, ry, rz in d:
        ax, ay, az = abs(rx), abs(ry), abs(rz)
        if ax >= ay and ax >= az:
            f, sc, tc, ma = (0, -rz, -ry, ax) if rx >= 0 else (1, rz, -ry, ax)
        elif ay >= az:
            f, sc, tc, ma = (2, rx, rz, ay) if ry >= 0 else (3, rx, -rz, ay)
        else:
            f, sc, tc, ma = (4, rx, -ry, az) if rz >= 0 else (5, -rx, -ry, az)
        faces.append(f)
        ss.append(0.5 * (sc / ma + 1))
        ts.append(0.5 * (tc / ma + 1))
    return np.array(faces), np.array(ss), np.array(ts)


def test_cube_lookup_matches_spec_table() -> None:
    rng = np.random.default_rng(1)
    d = rng.normal(size=(4000, 3))
    # add exact ties and axis directions
    d = np.vstack([d, [[1, 1, 0], [-1, 1, 1], [0, -2, 2], [0, 0, -1], [1, -1, -1], [-3, 0, 3]]])
    f, s, t = cube_lookup(d)
    f2, s2, t2 = _spec_table_lookup(d)
    assert np.array_equal(f, f2)
    assert np.allclose(s, s2) and np.allclose(t, t2)
    back = cube_direction(f, s, t)
    assert np.allclose(back, d / np.linalg.norm(d, axis=1, keepdims=True))


@pytest.mark.parametrize("name", list(CUBE_ARRANGEMENTS))
def test_arrangements_identity_and_solid_angles(name: str) -> None:
    # Each texel of the image looks where the cube texel it holds looks: direction -> face
    # texel (the OpenGL rule) -> the image position that face texel is packed to.
    n = 16
    d, ok, w = _arranged(name, n)
    where = pack_cube(np.arange(6 * n * n).reshape(6, n, n, 1), name)[..., 0]
    f, s, t = cube_lookup(d[ok])
    texel = (f * n + np.minimum((t * n).astype(int), n - 1)) * n + np.minimum(
        (s * n).astype(int), n - 1
    )
    assert np.array_equal(texel, where[ok])
    assert abs(w.sum() / (4 * np.pi) - 1) < 1e-9 and (w[~ok] == 0).all()
    faces = np.random.default_rng(0).random((6, n, n, 3)).astype(np.float32)
    assert np.array_equal(unpack_cube(pack_cube(faces, name), name), faces)


@pytest.mark.parametrize("name", ["hcross", "vcross"])
def test_cross_edges_line_up(name: str) -> None:
    # Any two texels next to each other in the cross image (both on faces) are neighbours on
    # the sphere: about one texel apart. A flipped or turned face would put them far apart.
    n = 16
    d, ok, _ = _arranged(name, n)
    step = 2.0 / n * 1.01  # the largest texel pitch (at a face centre), in radians
    for axis in (0, 1):
        a = np.moveaxis(d, axis, 0)
        m = np.moveaxis(ok, axis, 0)
        both = m[1:] & m[:-1]
        ang = np.arccos(np.clip(np.sum(a[1:] * a[:-1], axis=-1), -1, 1))
        assert ang[both].max() < step


def test_disc_layout_orientation() -> None:
    # Debevec: image centre +Z, up +Y, right +X; spheremap counts rows upwards.
    for name in ("mirrorball", "angular", "octahedral"):
        geo = LAYOUTS[name]
        sh = geo.shape(65)
        d = geo.texel_directions(sh)[0]
        assert np.allclose(d[32, 32], [0, 0, 1], atol=1e-9)
        assert d[32, 60, 0] > 0.3 and d[4, 32, 1] > 0.3
    d = LAYOUTS["spheremap"].texel_directions((1, 65, 65))[0]
    assert d[4, 32, 1] < -0.3
    geo = LAYOUTS["paraboloid"]
    d = geo.texel_directions(geo.shape(33))[0]
    assert np.allclose(d[16, 16], [0, 0, 1]) and np.allclose(d[16, 49], [0, 0, -1])


def test_spheremap_matches_the_opengl_formula() -> None:
    # OpenGL 4.6 compatibility spec, eq. 12.4: m = 2 sqrt(rx^2 + ry^2 + (rz + 1)^2),
    # s = rx / m + 1/2, t = ry / m + 1/2, with t = (j + 0.5) / N for row j.
    rng = np.random.default_rng(2)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d[:, 2] > -0.95]
    n = 64
    geo = LAYOUTS["spheremap"]
    _, x, y = geo.dir_to_texel(d, geo.shape(n))
    m = 2 * np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + (d[:, 2] + 1) ** 2)
    assert np.allclose(x / n, d[:, 0] / m + 0.5) and np.allclose(y / n, d[:, 1] / m + 0.5)


def test_paraboloid_is_the_heidrich_seidel_map() -> None:
    # Front: (a, b) = (x, y) / (1 + z) for z >= 0; back: (a, b) = (-x, y) / (1 - z).
    rng = np.random.default_rng(3)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    n = 32
    geo = LAYOUTS["paraboloid"]
    _, x, y = geo.dir_to_texel(d, geo.shape(n))
    back = d[:, 2] < 0
    a = np.where(back, -d[:, 0] / (1 - d[:, 2]), d[:, 0] / (1 + d[:, 2]))
    b = np.where(back, d[:, 1] / (1 - d[:, 2]), d[:, 1] / (1 + d[:, 2]))
    assert np.allclose(x, (a + 1) * n / 2 + np.where(back, n, 0))
    assert np.allclose(y, (1 - b) * n / 2)
