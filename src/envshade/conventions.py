"""Every coordinate convention of envshade, stated once.

Other modules import these tables and functions; none re-derives them. The prose version with
diagrams is ``docs/conventions.md``.

World
    Right-handed, +Y up, the default camera looks down -Z. Angles are radians. Radiance is
    linear RGB float32 (no colour management beyond sRGB encoding of LDR files).

Cube maps (OpenGL)
    Face order +X, -X, +Y, -Y, +Z, -Z (``GL_TEXTURE_CUBE_MAP_POSITIVE_X + i``). For a direction
    r = (rx, ry, rz) the face is picked by the major axis (largest |component|); ``sc``, ``tc``
    and ``ma`` come from the OpenGL specification's table (4.6 core, Table 8.19)::

        face  major axis  sc    tc    ma
        +X    +rx         -rz   -ry   rx
        -X    -rx         +rz   -ry   rx
        +Y    +ry         +rx   +rz   ry
        -Y    -ry         +rx   -rz   ry
        +Z    +rz         +rx   -ry   rz
        -Z    -rz         -rx   -ry   rz

    and s = (sc/|ma| + 1)/2, t = (tc/|ma| + 1)/2. A cube map is an array (6, N, N, C): element
    [f, j, i] is the texel centred at s = (i + 0.5)/N, t = (j + 0.5)/N, which is exactly the
    memory order glTexImage2D uploads (row j = 0 first). Ties between components of equal
    magnitude go to X before Y before Z; a zero major component counts as positive.

Lat-long (equirectangular)
    u in [0, 1) runs along columns, v in [0, 1] along rows; row 0 is +Y (v = 0), the centre
    column (u = 0.5) looks at -Z, u = 0.75 looks at +X, u = 0 at +Z, u = 0.25 at -X. With
    phi = 2 pi u and theta = pi v: d = (-sin(phi) sin(theta), cos(theta), cos(phi) sin(theta)).
    Texel (row j, column i) of an H x W map has its centre at u = (i + 0.5)/W, v = (j + 0.5)/H.

Mirror ball and angular probe (Debevec)
    The image centre shows +Z (the direction back toward the camera that photographed the
    probe), image up is +Y, image right is +X. Image coordinates (a, b) in [-1, 1]^2 with a to
    the right and b up; row 0 is the top (b = +1).

Rotations
    (yaw, pitch, roll) radians give R = R_y(yaw) R_x(pitch) R_z(roll) (:func:`rotation_matrix`);
    a rotated environment shows at R d the radiance that came from d.

Spherical harmonics
    Real, orthonormal over the sphere, no Condon-Shortley phase; coefficient index
    k = l (l + 1) + m. Band 1 is Y_{1,-1} ∝ y, Y_{1,0} ∝ z, Y_{1,1} ∝ x on world axes (the order
    three.js uses). Irradiance from radiance coefficients: E_lm = A_l L_lm with A0 = pi,
    A1 = 2 pi / 3, A2 = pi / 4 (Ramamoorthi & Hanrahan 2001, eq. 8-9).

Meshes
    Vertices (n, 3) float64, polygon faces of any size, counter-clockwise front faces (seen from
    outside the normal points toward the viewer). Functions take arrays and return new arrays.

Trim loops (parameter space)
    Outer loops counter-clockwise, holes clockwise, in the (u, v) plane with u to the right and
    v up.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "UP",
    "FORWARD",
    "RIGHT",
    "CUBE_FACE_NAMES",
    "CUBE_FACE_SUFFIXES",
    "CUBE_MAJOR_AXIS",
    "CUBE_MAJOR_SIGN",
    "CUBE_SC",
    "CUBE_TC",
    "cube_face_direction",
    "latlong_uv_to_dir",
    "latlong_dir_to_uv",
    "SH_BAND_FACTORS",
    "sh_index",
    "LUMINANCE",
    "luminance",
    "rotation_matrix",
]

#: World up (+Y), camera forward (-Z) and right (+X).
UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([0.0, 0.0, -1.0])
RIGHT = np.array([1.0, 0.0, 0.0])

#: Relative luminance of linear RGB (Rec. 709 / sRGB primaries, ITU-R BT.709 Y weights).
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def rotation_matrix(yaw: float = 0.0, pitch: float = 0.0, roll: float = 0.0) -> NDArray[np.float64]:
    """R = R_y(yaw) R_x(pitch) R_z(roll), radians, right-handed: yaw turns about +Y (up),
    pitch about +X (right), roll about +Z; a direction d moves to R d."""
    cy, sy, cp, sp_, cr, sr = (f(a) for a in (yaw, pitch, roll) for f in (math.cos, math.sin))
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp_], [0, sp_, cp]])
    rz = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1]])
    return ry @ rx @ rz


def luminance(rgb: ArrayLike) -> NDArray[np.floating]:
    """Luminance of ``rgb : (..., 3)`` linear RGB (or ``(..., 1)`` grey, or ``(...,)`` scalar).

    Keeps a float32 input float32; more than 3 channels (RGBA) uses the first three.
    """
    a = np.asarray(rgb)
    if a.ndim and a.shape[-1] >= 3:
        return a[..., :3] @ LUMINANCE.astype(a.dtype if a.dtype.kind == "f" else np.float64)
    if a.ndim and a.shape[-1] == 1:
        return a[..., 0]
    return a


#: Cube faces in OpenGL order.
CUBE_FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")
#: File-name suffixes of the ``faces`` layout, same order.
CUBE_FACE_SUFFIXES = ("px", "nx", "py", "ny", "pz", "nz")
#: For face f: index of the major axis and its sign.
CUBE_MAJOR_AXIS = np.array([0, 0, 1, 1, 2, 2])
CUBE_MAJOR_SIGN = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
#: For face f: sc = CUBE_SC[f, 1] * r[CUBE_SC[f, 0]] (axis, sign), likewise tc. OpenGL table 8.19.
CUBE_SC = np.array([(2, -1), (2, 1), (0, 1), (0, 1), (0, 1), (0, -1)])
CUBE_TC = np.array([(1, -1), (1, -1), (2, 1), (2, -1), (1, -1), (1, -1)])


def cube_face_direction(face: ArrayLike, sc: ArrayLike, tc: ArrayLike) -> NDArray[np.float64]:
    """Unnormalised direction for face coordinates in [-1, 1] (inverse of the OpenGL table).

    face : (n,) int in 0..5;  sc, tc : (n,) float in [-1, 1]  ->  (n, 3) float with |ma| = 1.
    """
    face = np.asarray(face, dtype=np.intp)
    sc = np.asarray(sc, dtype=np.float64)
    tc = np.asarray(tc, dtype=np.float64)
    face, sc, tc = np.broadcast_arrays(face, sc, tc)
    d = np.empty(face.shape + (3,), dtype=np.float64)
    ax = CUBE_MAJOR_AXIS[face]
    np.put_along_axis(d, ax[..., None], CUBE_MAJOR_SIGN[face][..., None], axis=-1)
    sa, ss = CUBE_SC[face, 0], CUBE_SC[face, 1]
    ta, ts = CUBE_TC[face, 0], CUBE_TC[face, 1]
    np.put_along_axis(d, sa[..., None], (ss * sc)[..., None], axis=-1)
    np.put_along_axis(d, ta[..., None], (ts * tc)[..., None], axis=-1)
    return d


def latlong_uv_to_dir(u: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Lat-long (u, v) in [0,1] to unit directions, (...) -> (..., 3). See module docstring."""
    phi = 2.0 * np.pi * np.asarray(u, dtype=np.float64)
    theta = np.pi * np.asarray(v, dtype=np.float64)
    st = np.sin(theta)
    return np.stack([-np.sin(phi) * st, np.cos(theta) * np.ones_like(phi), np.cos(phi) * st], -1)


def latlong_dir_to_uv(dirs: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit directions (..., 3) to lat-long (u in [0, 1), v in [0, 1])."""
    d = np.asarray(dirs, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    n = np.sqrt(x * x + y * y + z * z)
    u = np.mod(np.arctan2(-x, z) / (2.0 * np.pi), 1.0)
    v = np.arccos(np.clip(y / np.where(n > 0, n, 1.0), -1.0, 1.0)) / np.pi
    return u, v


#: Lambertian convolution factors A_l for l = 0, 1, 2 (Ramamoorthi & Hanrahan 2001).
SH_BAND_FACTORS = (np.pi, 2.0 * np.pi / 3.0, np.pi / 4.0)


def sh_index(l: int, m: int) -> int:
    """Flat coefficient index of (l, m): l (l + 1) + m."""
    if not -l <= m <= l:
        raise ValueError(f"SH order m={m} outside [-{l}, {l}]")
    return l * (l + 1) + m
