"""Cube maps: the OpenGL direction <-> face maps as functions, and the file arrangements:
crosses and strips (one image), ``faces`` (six images).

Every arrangement places the OpenGL faces (array order of :mod:`envshade.conventions`, row 0 at
t = 0) unflipped, so each face can be uploaded to glTexImage2D as it is; the only exception is
-Z in the vertical cross, turned by half a turn so that its edges touch +/-Y and +/-X::

    hcross (4:3)        vcross (3:4)       hstrip (6:1)          vstrip (1:6)
       . +Y .  .           . +Y .          +X -X +Y -Y +Z -Z     +X, -X, +Y, -Y, +Z, -Z
      -X +Z +X -Z         -X +Z +X                               from top to bottom
       . -Y .  .           . -Y .
                           . -Z .  (rotated 180 degrees)

With this placement every edge shared by two faces in the cross lines up texel for texel.
Cells marked ``.`` hold no data (zero radiance, zero solid angle).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .layouts import LAYOUTS

__all__ = ["cube_lookup", "cube_direction", "cube_texel_directions", "cube_solid_angles",
           "CUBE_ARRANGEMENTS", "pack_cube", "unpack_cube", "arrangement_face_size"]  # fmt: skip


def cube_lookup(dirs: ArrayLike) -> tuple[NDArray[np.intp], NDArray, NDArray]:
    """Face and face coordinates of directions, by the OpenGL major-axis rule.

    dirs : (..., 3) float, need not be normalised (the zero vector maps to +X, s = t = 0.5).
    Returns face (...) int in 0..5 (order +X,-X,+Y,-Y,+Z,-Z) and s, t (...) in [0, 1].
    """
    return LAYOUTS["cube"].dir_to_texel(np.asarray(dirs, np.float64), (6, 1, 1))


def cube_direction(face: ArrayLike, s: ArrayLike, t: ArrayLike) -> NDArray[np.floating]:
    """Unit direction of face coordinates (inverse of :func:`cube_lookup`), (..., 3)."""
    s64, t64 = np.asarray(s, np.float64), np.asarray(t, np.float64)
    return LAYOUTS["cube"].texel_to_dir(face, s64, t64, (6, 1, 1))[0]


def cube_texel_directions(n: int) -> NDArray[np.float64]:
    """Unit directions of every texel centre of an n x n cube: (6, n, n, 3), [f, row j, col i]."""
    return np.array(LAYOUTS["cube"].texel_directions((6, n, n)))


def cube_solid_angles(n: int) -> NDArray[np.float64]:
    """Exact solid angle of every texel of an n x n cube, (6, n, n); they sum to 4 pi."""
    return np.array(LAYOUTS["cube"].solid_angles((6, n, n)))


#: The cells of +X, -X, +Y, -Y, +Z in both crosses (they differ only in -Z's).
_CROSS = {0: (1, 2, 0), 1: (1, 0, 0), 2: (0, 1, 0), 3: (2, 1, 0), 4: (1, 1, 0)}
#: name -> (grid rows, grid columns, {face: (cell row, cell column, quarter turns)}).
CUBE_ARRANGEMENTS: dict[str, tuple[int, int, dict[int, tuple[int, int, int]]]] = {
    "hcross": (3, 4, {**_CROSS, 5: (1, 3, 0)}),
    "vcross": (4, 3, {**_CROSS, 5: (3, 1, 2)}),
    "hstrip": (1, 6, {f: (0, f, 0) for f in range(6)}),
    "vstrip": (6, 1, {f: (f, 0, 0) for f in range(6)}),
}


def _arr(name: str) -> tuple[int, int, dict[int, tuple[int, int, int]]]:
    if name not in CUBE_ARRANGEMENTS:
        raise ValueError(
            f"unknown cube arrangement {name!r}: use one of {', '.join(CUBE_ARRANGEMENTS)}"
        )
    return CUBE_ARRANGEMENTS[name]


def arrangement_face_size(name: str, height: int, width: int) -> int | None:
    """Face edge N if an image of height x width is ``name``'s aspect, else None."""
    rows, cols, _ = _arr(name)
    if height % rows or width % cols or height // rows != width // cols or height == 0:
        return None
    return height // rows


def pack_cube(faces: ArrayLike, name: str) -> NDArray[Any]:
    """(6, N, N, C) faces -> one image (rows N, cols N, C) in arrangement ``name``."""
    f = np.asarray(faces)
    rows, cols, slots = _arr(name)
    n = f.shape[1]
    img = np.zeros((rows * n, cols * n) + f.shape[3:], dtype=f.dtype)
    for face, (r, c, rot) in slots.items():
        img[r * n : (r + 1) * n, c * n : (c + 1) * n] = np.rot90(f[face], rot)
    return img


def unpack_cube(image: ArrayLike, name: str) -> NDArray[Any]:
    """One image in arrangement ``name`` -> (6, N, N, C) faces (ValueError on a wrong aspect)."""
    img = np.asarray(image)
    rows, cols, slots = _arr(name)
    n = arrangement_face_size(name, img.shape[0], img.shape[1])
    if n is None:
        raise ValueError(
            f"a {name} image is {cols}:{rows} (N*{cols} x N*{rows}), "
            f"got {img.shape[1]}x{img.shape[0]}"
        )
    out = np.empty((6, n, n) + img.shape[2:], dtype=img.dtype)
    for face, (r, c, rot) in slots.items():
        out[face] = np.rot90(img[r * n : (r + 1) * n, c * n : (c + 1) * n], -rot)
    return out
