"""Procedural environments for tests and demos (lat-long maps, linear RGB radiance).

``constant``     the white furnace: the same radiance from every direction.
``directional``  one light from a direction, a Gaussian lobe of angular ``spread`` whose total
                 power integral L d omega equals ``rgb`` (a delta in one texel for spread 0).
``sky``          Preetham, Shirley & Smits 1999 ("A practical analytic model for daylight"):
                 Perez luminance / chromaticity distributions with their turbidity fits,
                 xyY -> linear sRGB, in kcd/m^2; a sun disc (0.27 degree radius, luminance
                 1.6e6 kcd/m^2 attenuated by Rayleigh and Angstrom aerosol optical depth along
                 the Kasten-Young air mass, per channel at 650/550/450 nm) spread over at least
                 one texel with its power kept; below the horizon a Lambertian ground of
                 ``ground_albedo`` lit by the sky and sun above.
``studio``       a few soft-box area lights (key, fill, rim, top) on a dark vertical gradient.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .layouts import latlong_solid_angles, latlong_texel_directions
from .maps import LatLongMap

__all__ = ["constant", "directional", "sky", "studio", "sun_direction"]

F64 = NDArray[np.float64]

#: Zenith chromaticities x, y: M [theta^3, theta^2, theta, 1] . [t^2, t, 1] (Preetham's table).
_ZENITH_XY = np.array(
    [[[0.00166, -0.00375, 0.00209, 0.0], [-0.02903, 0.06377, -0.03202, 0.00394],
      [0.11693, -0.21196, 0.06052, 0.25886]],
     [[0.00275, -0.00610, 0.00317, 0.0], [-0.04214, 0.08970, -0.04153, 0.00516],
      [0.15346, -0.26756, 0.06670, 0.26688]]]
)  # fmt: skip
#: XYZ -> linear sRGB (Rec. 709 primaries, D65).
_XYZ_TO_RGB = np.array(
    [[3.2404542, -1.5371385, -0.4985314], [-0.9692660, 1.8760108, 0.0415560],
     [0.0556434, -0.2040259, 1.0572252]]
)  # fmt: skip


def _rgb3(rgb: ArrayLike) -> F64:
    a = np.asarray(rgb, dtype=np.float64).reshape(-1)
    if a.size not in (1, 3):
        raise ValueError(f"rgb must be one or three numbers, got {a.size}")
    return np.broadcast_to(a, (3,)).copy()


def constant(rgb: ArrayLike = 1.0, height: int = 32) -> LatLongMap:
    """The white furnace: radiance ``rgb`` everywhere; power 4 pi rgb."""
    c = _rgb3(rgb).astype(np.float32)
    return LatLongMap(np.broadcast_to(c, (height, 2 * height, 3)).copy())


def directional(
    direction: ArrayLike, rgb: ArrayLike = 1.0, spread: float = 0.05, height: int = 128
) -> LatLongMap:
    """A light from ``direction``: L ∝ exp((cos(angle) - 1) / spread^2), total power ``rgb``.

    spread : angular radius (radians) of the lobe (its standard deviation for small values);
    0 puts all the power in the texel that contains the direction.
    """
    d0 = np.asarray(direction, dtype=np.float64)
    d0 = d0 / np.linalg.norm(d0)
    dirs = latlong_texel_directions(height)
    w = latlong_solid_angles(height)
    if spread <= 0:
        cos = _dot3(dirs, d0)
        g = (cos >= cos.max()).astype(np.float64)
    else:
        g = np.exp((_dot3(dirs, d0) - 1.0) / (spread * spread))
    g /= (g * w).sum()
    return LatLongMap((g[..., None] * _rgb3(rgb)).astype(np.float32))


def sun_direction(elevation: float, azimuth: float = 0.0) -> F64:
    """Unit direction of a sun ``elevation`` radians above the horizon; azimuth 0 is -Z and
    positive azimuth turns towards -X (counter-clockwise seen from above, about +Y)."""
    ce = math.cos(elevation)
    return np.array([-math.sin(azimuth) * ce, math.sin(elevation), -math.cos(azimuth) * ce])


def _perez(theta_cos: F64, gamma: F64, coef: tuple[float, float, float, float, float]) -> F64:
    a, b, c, d, e = coef
    return (1.0 + a * np.exp(b / theta_cos)) * (
        1.0 + c * np.exp(d * gamma) + e * np.cos(gamma) ** 2
    )


def sky(sun_elevation: float = math.radians(30.0), turbidity: float = 3.0, height: int = 128,
        sun_azimuth: float = 0.0, ground_albedo: float = 0.3, sun: bool = True
        ) -> LatLongMap:  # fmt: skip
    """Preetham et al. 1999 clear sky with a sun disc and a ground plane, in kcd/m^2.

    sun_elevation, sun_azimuth : radians (see :func:`sun_direction`); turbidity : 1.7 .. 10.
    """
    if not 1.0 <= turbidity <= 20.0:
        raise ValueError(f"turbidity must be in [1, 20], got {turbidity}")
    t = float(turbidity)
    s = sun_direction(sun_elevation, sun_azimuth)
    theta_s = math.acos(max(-1.0, min(1.0, s[1])))
    dirs = latlong_texel_directions(height)
    w = latlong_solid_angles(height)
    up = dirs[..., 1] > 0
    cos_t = np.maximum(dirs[..., 1], 0.01)
    gamma = np.arccos(np.clip(_dot3(dirs, s), -1.0, 1.0))
    cy = (0.1787 * t - 1.4630, -0.3554 * t + 0.4275, -0.0227 * t + 5.3251,
          0.1206 * t - 2.5771, -0.0670 * t + 0.3703)  # fmt: skip
    cx = (-0.0193 * t - 0.2592, -0.0665 * t + 0.0008, -0.0004 * t + 0.2125,
          -0.0641 * t - 0.8989, -0.0033 * t + 0.0452)  # fmt: skip
    cyy = (-0.0167 * t - 0.2608, -0.0950 * t + 0.0092, -0.0079 * t + 0.2102,
           -0.0441 * t - 1.6537, -0.0109 * t + 0.0529)  # fmt: skip
    th = min(theta_s, math.pi / 2)
    chi = (4.0 / 9.0 - t / 120.0) * (math.pi - 2.0 * th)
    yz = max((4.0453 * t - 4.9710) * math.tan(chi) - 0.2155 * t + 2.4192, 0.0)
    xz, yzc = _ZENITH_XY @ np.array([th**3, th**2, th, 1.0]) @ np.array([t * t, t, 1.0])
    one = np.ones(1)

    def dist(coef: tuple[float, float, float, float, float], zen: float) -> F64:
        return zen * _perez(cos_t, gamma, coef) / _perez(one, np.array([th]), coef)[0]

    Y = np.maximum(dist(cy, yz), 0.0)
    x = dist(cx, xz)
    y = np.maximum(dist(cyy, yzc), 1e-6)
    X = x * Y / y
    Z = (1.0 - x - y) * Y / y
    rgb = np.einsum("...k,jk->...j", np.stack([X, Y, Z], axis=-1), _XYZ_TO_RGB)
    rgb = np.where(up[..., None], np.maximum(rgb, 0.0), 0.0)
    if sun and s[1] > -0.01:
        rgb += _sun_disc(dirs, w, s, t, theta_s)
    # Lambertian ground lit by everything above the horizon: L = albedo E / pi.
    e = ((rgb * np.maximum(dirs[..., 1:2], 0.0)) * w[..., None]).sum(axis=(0, 1))
    rgb = np.where(up[..., None], rgb, ground_albedo * e / math.pi)
    return LatLongMap(rgb.astype(np.float32))


def _dot3(dirs: F64, v: F64) -> F64:
    """dirs (..., 3) . v (3,), without BLAS (a multithreaded BLAS call leaves its threads
    spinning on the cores for a while, which stalls the threads of a conversion after it)."""
    return dirs[..., 0] * v[0] + dirs[..., 1] * v[1] + dirs[..., 2] * v[2]


def _sun_disc(dirs: F64, w: F64, s: F64, t: float, theta_s: float) -> F64:
    radius = math.radians(0.2665)
    omega_sun = 2.0 * math.pi * (1.0 - math.cos(radius))
    zen_deg = math.degrees(min(theta_s, math.radians(90.0)))
    airmass = 1.0 / (math.cos(math.radians(zen_deg)) + 0.50572 * (96.07995 - zen_deg) ** -1.6364)
    lam = np.array([0.65, 0.55, 0.45])  # micrometres
    beta = 0.04608 * t - 0.04586
    tau = (0.008735 * lam**-4.08 + beta * lam**-1.3) * airmass
    power = 1.6e6 * np.exp(-tau) * omega_sun  # kcd/m^2 x sr, per channel
    # Spread over at least about one texel so the disc is not lost between texel centres.
    h = dirs.shape[0]
    r = max(radius, 1.2 * math.pi / h)
    ang = np.arccos(np.clip(_dot3(dirs, s), -1.0, 1.0))
    g = np.clip(1.0 - ang / r, 0.0, None)
    g *= dirs[..., 1] > -0.01
    tot = (g * w).sum()
    if tot <= 0:
        return np.zeros(dirs.shape[:-1] + (3,))
    return (g / tot)[..., None] * power


def _softbox(dirs: F64, centre: F64, half: tuple[float, float], soft: float) -> F64:
    c = centre / np.linalg.norm(centre)
    ref = np.array([0.0, 1.0, 0.0]) if abs(c[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    right = np.cross(c, ref)
    right /= np.linalg.norm(right)
    upv = np.cross(right, c)
    fwd = _dot3(dirs, c)
    u = np.arctan2(_dot3(dirs, right), fwd)
    v = np.arctan2(_dot3(dirs, upv), fwd)

    def edge(a: F64, h: float) -> F64:
        z = np.clip((h - np.abs(a)) / soft + 0.5, 0.0, 1.0)
        return z * z * (3.0 - 2.0 * z)

    return edge(u, half[0]) * edge(v, half[1]) * (fwd > 0)


def studio(height: int = 128) -> LatLongMap:
    """Soft boxes (key upper left front, fill right, rim behind, a top panel) over a dark
    vertical gradient (0.03 at the floor to 0.12 overhead)."""
    dirs = latlong_texel_directions(height)
    y = dirs[..., 1:2]
    rgb = np.broadcast_to(0.03 + 0.09 * (0.5 + 0.5 * y), dirs.shape[:-1] + (3,)).copy()
    rgb *= np.array([1.0, 0.98, 0.95])
    boxes = [((-0.7, 0.45, -0.55), (0.35, 0.25), (12.0, 11.5, 10.5)),
             ((0.9, 0.15, -0.3), (0.25, 0.35), (3.0, 3.2, 3.6)),
             ((0.2, 0.5, 0.85), (0.15, 0.4), (6.0, 6.0, 6.5)),
             ((0.0, 1.0, 0.0), (0.3, 0.3), (2.0, 2.0, 2.0))]  # fmt: skip
    for centre, half, colour in boxes:
        rgb += _softbox(dirs, np.array(centre), half, 0.05)[..., None] * np.array(colour)
    return LatLongMap(rgb.astype(np.float32))
