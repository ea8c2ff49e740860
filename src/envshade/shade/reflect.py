"""Reflection, refraction and Schlick's Fresnel: twins of ``mirror.frag`` and ``glass.frag``.

Vectors follow GLSL: ``reflect(i, n)`` and ``refract(i, n, eta)`` take the incident direction
``i`` pointing *toward* the surface (from the eye), ``n`` the unit normal, and ``eta`` the ratio
n1 / n2 of refractive indices (air to glass: 1 / 1.5).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._util import as_lookup, dot, normalize

__all__ = ["reflect", "refract", "schlick", "f0_from_ior", "mirror", "glass"]


def reflect(i: ArrayLike, n: ArrayLike) -> NDArray[np.float64]:
    """GLSL reflect: i - 2 (n . i) n.  i, n : (..., 3) -> (..., 3)."""
    i = np.asarray(i, np.float64)
    n = np.asarray(n, np.float64)
    return i - 2.0 * dot(n, i)[..., None] * n


def refract(i: ArrayLike, n: ArrayLike, eta: ArrayLike) -> NDArray[np.float64]:
    """GLSL refract (Snell's law); total internal reflection gives the zero vector.

    i, n : (..., 3) unit;  eta : scalar or (...) ratio n1/n2  ->  (..., 3).
    """
    i = np.asarray(i, np.float64)
    n = np.asarray(n, np.float64)
    eta = np.asarray(eta, np.float64)
    c = dot(n, i)
    k = 1.0 - eta * eta * (1.0 - c * c)
    t = eta[..., None] * i - (eta * c + np.sqrt(np.maximum(k, 0.0)))[..., None] * n
    return np.where((k < 0.0)[..., None], 0.0, t)


def f0_from_ior(ior: ArrayLike) -> NDArray[np.float64]:
    """Reflectance at normal incidence from air into a medium of index ``ior``: ((n-1)/(n+1))^2."""
    n = np.asarray(ior, np.float64)
    return ((n - 1.0) / (n + 1.0)) ** 2


def schlick(cos_theta: ArrayLike, f0: ArrayLike) -> NDArray[np.float64]:
    """Schlick's Fresnel approximation F0 + (1 - F0)(1 - cos)^5 (Schlick 1994, eq. 24)."""
    c = np.clip(np.asarray(cos_theta, np.float64), 0.0, 1.0)
    f0 = np.asarray(f0, np.float64)
    return f0 + (1.0 - f0) * (1.0 - c) ** 5


def mirror(
    normals: ArrayLike,
    view_dirs: ArrayLike,
    env: Any,
    tint: ArrayLike = (1.0, 1.0, 1.0),
    fresnel: float = 0.0,
    f0: float = 0.04,
) -> NDArray[np.float64]:
    """Reflection mapping: tint * mix(1, F, fresnel) * L(reflect(-v, n)).

    normals : (..., 3) unit; view_dirs : (..., 3) unit, from the surface toward the eye;
    env : EnvMap or callable; returns radiance (..., 3).
    """
    n = normalize(normals)
    v = normalize(view_dirs)
    r = reflect(-v, n)
    f = schlick(dot(n, v), f0)
    w = 1.0 + fresnel * (f - 1.0)
    return np.asarray(tint, np.float64) * w[..., None] * as_lookup(env)(r)


def glass(
    normals: ArrayLike,
    view_dirs: ArrayLike,
    env: Any,
    ior: float = 1.5,
    dispersion: float = 0.02,
    tint: ArrayLike = (1.0, 1.0, 1.0),
) -> NDArray[np.float64]:
    """Refraction with chromatic dispersion and Schlick Fresnel (the one-surface "bubble").

    Each colour channel c refracts with its own index ior_c = ior + (c - 1) dispersion
    (red bends least); the result is F L(reflect) + (1 - F) tint L(refract_c), with
    F = schlick(n . v, f0_from_ior(ior)). Shapes as in :func:`mirror`.
    """
    n = normalize(normals)
    v = normalize(view_dirs)
    look = as_lookup(env)
    i = -v
    r = reflect(i, n)
    f = schlick(dot(n, v), f0_from_ior(ior))[..., None]
    out = f * look(r)
    tint_a = np.asarray(tint, np.float64)
    for c in range(3):  # three colour channels, each a vectorized lookup
        t = refract(i, n, 1.0 / (ior + (c - 1) * dispersion))
        out[..., c] += (1.0 - f[..., 0]) * tint_a[c] * look(t)[..., c]
    return out
