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

__all__ = [
    "reflect",
    "refract",
    "refract_or_reflect",
    "schlick",
    "f0_from_ior",
    "fresnel_dielectric",
    "mirror",
    "glass",
    "glass_two_interface",
]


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


def refract_or_reflect(i: ArrayLike, n: ArrayLike, eta: ArrayLike) -> NDArray[np.float64]:
    """:func:`refract`, but the reflected ray under total internal reflection (never zero).

    Twin of ``refract_or_reflect`` in refraction.glsl. i, n (..., 3) unit; eta n1/n2.
    """
    t = refract(i, n, eta)
    tir = dot(t, t) == 0.0
    return np.where(tir[..., None], reflect(i, n), t)


def fresnel_dielectric(i: ArrayLike, n: ArrayLike, eta: ArrayLike) -> NDArray[np.float64]:
    """Schlick's Fresnel of a dielectric interface, 1 under total internal reflection: (...).

    The cosine is taken on the less dense side (Schlick 1994; the transmitted side when
    eta = n1 / n2 > 1), f0 = ((1 - eta) / (1 + eta))^2. i toward the surface, n facing it.
    """
    i = np.asarray(i, np.float64)
    n = np.asarray(n, np.float64)
    eta = np.asarray(eta, np.float64)
    c = -dot(n, i)
    k = 1.0 - eta * eta * (1.0 - c * c)
    r = (1.0 - eta) / (1.0 + eta)
    cos = np.where(eta > 1.0, np.sqrt(np.maximum(k, 0.0)), c)
    return np.where(k < 0.0, 1.0, schlick(cos, r * r))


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
    """Refraction at one interface with chromatic dispersion and Fresnel: twin of glass.frag.

    Each colour channel c refracts with its own index ior_c = ior + (c - 1) dispersion
    (red bends least); the result is F L(reflect) + (1 - F) tint L(t_c), with
    F = fresnel_dielectric(-v, n, 1 / ior) and t_c the refracted ray, or the reflected one
    under total internal reflection (ior < 1). Shapes as in :func:`mirror`.
    """
    n = normalize(normals)
    v = normalize(view_dirs)
    look = as_lookup(env)
    i = -v
    r = reflect(i, n)
    f = fresnel_dielectric(i, n, 1.0 / ior)[..., None]
    out = f * look(r)
    tint_a = np.asarray(tint, np.float64)
    for c in range(3):  # three colour channels, each a vectorized lookup
        t = refract_or_reflect(i, n, 1.0 / (ior + (c - 1) * dispersion))
        out[..., c] += (1.0 - f[..., 0]) * tint_a[c] * look(t)[..., c]
    return out


def glass_two_interface(
    positions: ArrayLike,
    normals: ArrayLike,
    view_dirs: ArrayLike,
    pixels: ArrayLike,
    back_position: ArrayLike,
    back_normal: ArrayLike,
    back_covered: ArrayLike,
    view_proj: ArrayLike,
    env: Any,
    ior: float = 1.5,
    dispersion: float = 0.02,
    tint: ArrayLike = (1.0, 1.0, 1.0),
) -> NDArray[np.float64]:
    """Refraction in at the front and out at the back (Wyman 2005, d_V only): glass.frag.

    positions, normals, view_dirs (n, 3) world front-surface pixels; pixels (n, 2) their
    (column, row) in the buffers; back_position, back_normal (H, W, 3) and back_covered
    (H, W) the nearest back faces (outward normals), rows as the framebuffer (row 0 first
    drawn); view_proj (4, 4) the matrix that drew them. Per channel: T1 = refract at the
    front (the reflected ray if the light cannot enter), exit point P + |B(p) - P| T1 with B(p)
    the back face seen through this pixel, exit normal read where that point projects (this
    pixel's if it lands off the object or behind the eye), T2 = refract_or_reflect out.
    """
    p = np.asarray(positions, np.float64)
    n = normalize(normals)
    v = normalize(view_dirs)
    px = np.asarray(pixels, np.intp)
    bpos = np.asarray(back_position, np.float64)
    bnrm = np.asarray(back_normal, np.float64)
    bcov = np.asarray(back_covered, bool)
    vp = np.asarray(view_proj, np.float64)
    h, w = bcov.shape
    look = as_lookup(env)
    i = -v
    f = fresnel_dielectric(i, n, 1.0 / ior)[..., None]
    out = f * look(reflect(i, n))
    here_cov = bcov[px[:, 1], px[:, 0]]
    here_n = bnrm[px[:, 1], px[:, 0]]
    dist = np.linalg.norm(bpos[px[:, 1], px[:, 0]] - p, axis=-1)
    tint_a = np.asarray(tint, np.float64)
    for c in range(3):
        eta_c = ior + (c - 1) * dispersion
        t = refract(i, n, 1.0 / eta_c)
        enters = dot(t, t) > 0.0
        p2 = p + dist[:, None] * t
        clip = np.concatenate([p2, np.ones((len(p2), 1))], -1) @ vp.T
        ndc = clip[:, :2] / np.where(clip[:, 3:] != 0, clip[:, 3:], 1.0)
        q = np.floor((ndc * 0.5 + 0.5) * [w, h]).astype(np.intp)
        qx, qy = np.clip(q[:, 0], 0, w - 1), np.clip(q[:, 1], 0, h - 1)
        ok = bcov[qy, qx] & (clip[:, 3] > 0)
        n2 = np.where(ok[:, None], bnrm[qy, qx], here_n)
        t2 = refract_or_reflect(t, -normalize(n2), eta_c)
        d = np.where((enters & here_cov)[:, None], t2, t)
        d = np.where(enters[:, None], d, reflect(i, n))
        out[..., c] += (1.0 - f[..., 0]) * tint_a[c] * look(d)[..., c]
    return out
