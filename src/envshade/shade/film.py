"""Thin-film interference: the soap bubble, twin of ``bubble.frag``.

A film of index n_f and thickness d (nm) in air reflects, by the Airy sum over its two faces
with amplitudes r and -r (Born & Wolf, Principles of Optics, 7.6.1),

    R(lambda) = 2 F (1 - cos delta) / (1 + F^2 - 2 F cos delta),
    delta = 4 pi n_f d cos(theta_t) / lambda,

with F = r^2 the one-face reflectance (Schlick, f0 from n_f). Each colour channel averages
R over 4 wavelengths of its band (red 600-700, green 500-600, blue 400-500 nm). The rest of
the light passes straight through: a thin parallel film does not bend the ray.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._util import as_lookup, dot, normalize
from .reflect import f0_from_ior, reflect, schlick

__all__ = ["BANDS_NM", "film_reflectance", "film_thickness", "bubble"]

#: Lower edge of each channel's 100 nm band (red, green, blue).
BANDS_NM = (600.0, 500.0, 400.0)
#: The three unit directions and frequency factors of the thickness field's sines.
_WAVES = np.array([[0.8, 0.6, 0.0], [-0.36, 0.48, 0.8], [0.6, -0.64, 0.48]])
_FREQ = np.array([1.0, 1.7, 2.9])
_DRIFT = np.array([1.0, -1.0, 2.0])


def film_reflectance(
    cos_i: ArrayLike, thickness_nm: ArrayLike, film_ior: float = 1.33
) -> NDArray[np.float64]:
    """Band-averaged reflectance (..., 3) of a film in air at incidence cosines cos_i (...)."""
    c = np.clip(np.asarray(cos_i, np.float64), 0.0, 1.0)
    d = np.asarray(thickness_nm, np.float64)
    eta = 1.0 / film_ior
    ct = np.sqrt(1.0 - eta * eta * (1.0 - c * c))
    f = schlick(c, f0_from_ior(film_ior))
    path = film_ior * d * ct
    out = []
    for lo in BANDS_NM:
        lam = lo + 25.0 * (np.arange(4) + 0.5)
        cd = np.cos(4.0 * np.pi * path[..., None] / lam)
        fk = f[..., None]
        out.append(np.mean(2.0 * fk * (1.0 - cd) / (1.0 + fk * fk - 2.0 * fk * cd), axis=-1))
    return np.stack(out, -1)


def film_thickness(
    positions: ArrayLike,
    thickness: float = 400.0,
    swirl: float = 0.0,
    scale: float = 3.0,
    time: float = 0.0,
) -> NDArray[np.float64]:
    """Film thickness (...) in nm at world positions (..., 3): the mean ``thickness`` plus
    ``swirl`` times the mean of three sines along fixed directions (frequencies ``scale``,
    1.7 and 2.9 times it), drifting by whole periods as ``time`` runs over [0, 1); >= 0."""
    p = np.asarray(positions, np.float64)
    t = 2.0 * np.pi * float(time)
    arg = scale * _FREQ * (p @ _WAVES.T) + _DRIFT * t
    w = np.sin(arg).sum(-1)
    return np.maximum(thickness + swirl * w / 3.0, 0.0)


def bubble(
    positions: ArrayLike,
    normals: ArrayLike,
    view_dirs: ArrayLike,
    env: Any,
    thickness: float = 400.0,
    film_ior: float = 1.33,
    swirl: float = 0.0,
    scale: float = 3.0,
    time: float = 0.0,
    rotation: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Radiance (..., 3) of a soap film: R L(reflect(-v, n)) + (1 - R) L(-v).

    positions (world, for the thickness field), normals, view_dirs (..., 3); env : lookup in
    the environment's frame, ``rotation`` (3, 3) world -> that frame (None: the same).
    """
    n = normalize(normals)
    v = normalize(view_dirs)
    rot = np.eye(3) if rotation is None else np.asarray(rotation, np.float64)
    look = as_lookup(env)
    d = film_thickness(positions, thickness, swirl, scale, time)
    r = film_reflectance(dot(n, v), d, film_ior)
    refl = look(reflect(-v, n) @ rot.T)
    thru = look(-v @ rot.T)
    return np.asarray(r * refl + (1.0 - r) * thru, np.float64)
