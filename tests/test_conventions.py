"""Cube-face selection against the OpenGL specification's table, and the lat-long axes."""

from __future__ import annotations

import numpy as np
import pytest

from envshade.conventions import latlong_dir_to_uv, latlong_uv_to_dir, sh_index
from envshade.envmap import cube_direction, cube_lookup, cube_texel_directions

# OpenGL 4.6 core, Table 8.19, written out literally: major axis -> (face, sc, tc, ma).
SPEC = {
    (0, +1): (0, lambda x, y, z: (-z, -y, x)),
    (0, -1): (1, lambda x, y, z: (z, -y, x)),
    (1, +1): (2, lambda x, y, z: (x, z, y)),
    (1, -1): (3, lambda x, y, z: (x, -z, y)),
    (2, +1): (4, lambda x, y, z: (x, -y, z)),
    (2, -1): (5, lambda x, y, z: (-x, -y, z)),
}


def spec_lookup(d: np.ndarray) -> tuple[int, float, float]:
    ax = int(np.argmax(np.abs(d)))
    sign = 1 if d[ax] >= 0 else -1
    face, f = SPEC[(ax, sign)]
    sc, tc, ma = f(*d)
    return face, (sc / abs(ma) + 1) / 2, (tc / abs(ma) + 1) / 2


def test_cube_lookup_matches_spec_table_on_random_directions() -> None:
    rng = np.random.default_rng(1)
    d = rng.normal(size=(5000, 3))
    face, s, t = cube_lookup(d)
    for k in range(len(d)):
        f, ss, tt = spec_lookup(d[k])
        assert face[k] == f
        assert s[k] == pytest.approx(ss, abs=1e-12)
        assert t[k] == pytest.approx(tt, abs=1e-12)


def test_cube_lookup_axes_and_ties() -> None:
    face, s, t = cube_lookup(np.eye(3).tolist() + (-np.eye(3)).tolist())
    assert face.tolist() == [0, 2, 4, 1, 3, 5]
    assert np.allclose(s, 0.5) and np.allclose(t, 0.5)
    # Ties: X before Y before Z.
    assert cube_lookup([1.0, 1.0, 1.0])[0] == 0
    assert cube_lookup([0.0, -1.0, 1.0])[0] == 3


def test_cube_direction_inverts_lookup() -> None:
    rng = np.random.default_rng(2)
    d = rng.normal(size=(2000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    back = cube_direction(*cube_lookup(d))
    assert np.allclose(back, d, atol=1e-12)


def test_cube_texel_rows_follow_t() -> None:
    # Row 0 of +Z is t near 0, i.e. tc = -1 -> ry = +1 (top); column 0 is s near 0 -> rx = -1.
    d = cube_texel_directions(8)
    assert d[4, 0, 4, 1] > 0.5 and d[4, 4, 0, 0] < -0.5
    assert d.shape == (6, 8, 8, 3)


def test_latlong_axes() -> None:
    assert np.allclose(latlong_uv_to_dir(0.5, 0.5), [0, 0, -1], atol=1e-12)
    assert np.allclose(latlong_uv_to_dir(0.75, 0.5), [1, 0, 0], atol=1e-12)
    assert np.allclose(latlong_uv_to_dir(0.25, 0.5), [-1, 0, 0], atol=1e-12)
    assert np.allclose(latlong_uv_to_dir(0.0, 0.5), [0, 0, 1], atol=1e-12)
    assert np.allclose(latlong_uv_to_dir(0.3, 0.0), [0, 1, 0], atol=1e-12)
    rng = np.random.default_rng(3)
    d = rng.normal(size=(1000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    u, v = latlong_dir_to_uv(d)
    assert np.allclose(latlong_uv_to_dir(u, v), d, atol=1e-12)


def test_sh_index() -> None:
    assert [sh_index(1, -1), sh_index(1, 0), sh_index(1, 1), sh_index(2, -2)] == [1, 2, 3, 4]
    with pytest.raises(ValueError):
        sh_index(1, 2)
