"""Cube-map direction <-> texel maps (OpenGL conventions from :mod:`envshade.conventions`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..conventions import CUBE_SC, CUBE_TC, cube_face_direction

__all__ = ["cube_lookup", "cube_direction", "cube_texel_directions", "cube_solid_angles"]


def cube_lookup(
    dirs: ArrayLike,
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
    """Face and face coordinates of directions, by the OpenGL major-axis rule.

    dirs : (..., 3) float, need not be normalised (the zero vector maps to +X, s = t = 0.5).
    Returns face (...) int in 0..5 (order +X,-X,+Y,-Y,+Z,-Z) and s, t (...) in [0, 1].
    Ties: X wins over Y over Z; a zero major component counts as positive.
    """
    d = np.asarray(dirs, dtype=np.float64)
    a = np.abs(d)
    ax = np.where(
        (a[..., 0] >= a[..., 1]) & (a[..., 0] >= a[..., 2]),
        0,
        np.where(a[..., 1] >= a[..., 2], 1, 2),
    )
    ma = np.take_along_axis(d, ax[..., None], -1)[..., 0]
    face = 2 * ax + (ma < 0)
    inv = 1.0 / np.where(ma == 0, 1.0, np.abs(ma))
    sc = CUBE_SC[face, 1] * np.take_along_axis(d, CUBE_SC[face, 0][..., None], -1)[..., 0]
    tc = CUBE_TC[face, 1] * np.take_along_axis(d, CUBE_TC[face, 0][..., None], -1)[..., 0]
    return face.astype(np.intp), 0.5 * (sc * inv + 1.0), 0.5 * (tc * inv + 1.0)


def cube_direction(face: ArrayLike, s: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Unit direction of face coordinates: the inverse of :func:`cube_lookup`.

    face : (...) int;  s, t : (...) float in [0, 1]  ->  (..., 3) unit vectors.
    """
    d = cube_face_direction(
        face, 2.0 * np.asarray(s, float) - 1.0, 2.0 * np.asarray(t, float) - 1.0
    )
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def cube_texel_directions(n: int) -> NDArray[np.float64]:
    """Unit directions of every texel centre of an n x n cube: (6, n, n, 3), [f, row j, col i]."""
    c = (np.arange(n) + 0.5) / n
    t, s = np.meshgrid(c, c, indexing="ij")
    f = np.arange(6)[:, None, None]
    return cube_direction(f, s[None], t[None])


def cube_solid_angles(n: int) -> NDArray[np.float64]:
    """Exact solid angle of every texel of an n x n cube, (6, n, n); they sum to 4 pi.

    Uses the closed form of the solid angle subtended by the rectangle [0,x] x [0,y] of the unit
    face plane, atan2(x y, sqrt(x^2 + y^2 + 1)), differenced over the texel corners.
    """
    e = np.linspace(-1.0, 1.0, n + 1)
    x, y = np.meshgrid(e, e, indexing="ij")
    area = np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))
    w = area[1:, 1:] - area[:-1, 1:] - area[1:, :-1] + area[:-1, :-1]
    return np.broadcast_to(w.T, (6, n, n)).copy()
