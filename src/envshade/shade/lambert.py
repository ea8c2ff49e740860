"""Lambertian diffuse from environment light: twins of ``diffuse``, ``sh`` and ``lights``.

All three return outgoing radiance L = (albedo / pi) E(n), where E is the irradiance:
looked up in an irradiance cube, summed from 9 SH irradiance coefficients, or summed over
directional lights, B = c sum_j max(0, d_j . n) i_j with c = albedo / pi.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._util import as_lookup, normalize

__all__ = ["SH9_CONSTANTS", "sh9_basis", "lambert_irradiance", "lambert_sh", "lambert_lights"]

#: Normalisation constants of the real orthonormal SH basis up to l = 2 (index l (l + 1) + m).
SH9_CONSTANTS = np.array(
    [
        0.5 * np.sqrt(1.0 / np.pi),
        0.5 * np.sqrt(3.0 / np.pi),
        0.5 * np.sqrt(3.0 / np.pi),
        0.5 * np.sqrt(3.0 / np.pi),
        0.5 * np.sqrt(15.0 / np.pi),
        0.5 * np.sqrt(15.0 / np.pi),
        0.25 * np.sqrt(5.0 / np.pi),
        0.5 * np.sqrt(15.0 / np.pi),
        0.25 * np.sqrt(15.0 / np.pi),
    ]
)


def sh9_basis(dirs: ArrayLike) -> NDArray[np.float64]:
    """The 9 real SH basis functions at unit directions: (..., 3) -> (..., 9).

    Order (envshade.conventions): 1, y, z, x, xy, yz, 3z^2 - 1, xz, x^2 - y^2 (times constants).
    """
    d = np.asarray(dirs, np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    b = np.stack(
        [np.ones_like(x), y, z, x, x * y, y * z, 3.0 * z * z - 1.0, x * z, x * x - y * y], -1
    )
    return b * SH9_CONSTANTS


def lambert_irradiance(
    normals: ArrayLike, irradiance: Any, albedo: ArrayLike = (0.8, 0.8, 0.8)
) -> NDArray[np.float64]:
    """albedo / pi * E(n), with E looked up in an irradiance map (CubeMap or callable)."""
    n = normalize(normals)
    return np.asarray(albedo, np.float64) / np.pi * as_lookup(irradiance)(n)


def lambert_sh(
    normals: ArrayLike, sh_irradiance: ArrayLike, albedo: ArrayLike = (0.8, 0.8, 0.8)
) -> NDArray[np.float64]:
    """albedo / pi * max(0, sum_k E_k Y_k(n)) with 9 SH *irradiance* coefficients (9, 3).

    Irradiance coefficients are A_l L_lm (Ramamoorthi & Hanrahan 2001); see conventions.
    The sum is clamped at 0 per channel: under a sun or a bright lamp the order-2 truncation
    rings below zero on the far side, and irradiance is never negative (twin of sh.frag).
    normals (..., 3) -> radiance (..., 3).
    """
    n = normalize(normals)
    e = np.maximum(sh9_basis(n) @ np.asarray(sh_irradiance, np.float64), 0.0)
    return np.asarray(albedo, np.float64) / np.pi * e


def lambert_lights(
    normals: ArrayLike,
    directions: ArrayLike,
    intensities: ArrayLike,
    albedo: ArrayLike = (0.8, 0.8, 0.8),
) -> NDArray[np.float64]:
    """B = (albedo / pi) sum_j max(0, d_j . n) i_j.

    normals (..., 3); directions (k, 3) unit, toward the light; intensities (k, 3) irradiance
    of each light at normal incidence (e.g. the summed L dω of a median-cut region).
    """
    n = normalize(normals)
    d = np.asarray(directions, np.float64).reshape(-1, 3)
    i = np.asarray(intensities, np.float64).reshape(-1, 3)
    w = np.maximum(n @ d.T, 0.0)
    return np.asarray(albedo, np.float64) / np.pi * (w @ i)
