"""Find a mirror ball in a photo and unwrap it to the mirror-ball layout.

Pixel coordinates: x to the right, y down, pixel (row j, column i) covers [i, i+1) x [j, j+1),
so its centre is (i + 0.5, j + 0.5). A ball is (cx, cy, r) in these units.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from ..checks import as_float, as_int
from ..conventions import LUMINANCE
from ..errors import EnvshadeError

__all__ = ["find_ball", "refine_ball", "unwrap_ball"]

F64 = NDArray[np.float64]


def _log_gray(image: ArrayLike) -> F64:
    """(H, W) log luminance of a radiance or 8-bit image, for edge work (scale-free)."""
    img = np.asarray(image, dtype=np.float64)
    if img.ndim == 3:
        img = img[..., :3] @ np.asarray(LUMINANCE, np.float64) if img.shape[2] >= 3 else img[..., 0]
    if img.ndim != 2:
        raise EnvshadeError(f"image must be (H, W) or (H, W, C), got shape {img.shape}")
    pos = img[img > 0]
    floor = float(np.percentile(pos, 1)) * 0.5 if pos.size else 1.0
    return np.log(np.maximum(img, floor))


def _hough(gray: F64, rmin: int, rmax: int) -> tuple[float, float, float] | None:
    import cv2  # (opencv-python-headless: only the circle detector needs it)

    lo, hi = np.percentile(gray, [0.5, 99.5])
    u8 = np.clip((gray - lo) / max(hi - lo, 1e-12) * 255.0, 0, 255).astype(np.uint8)
    u8 = cv2.GaussianBlur(u8, (5, 5), 1.5)
    H, W = gray.shape
    found = cv2.HoughCircles(
        u8,
        cv2.HOUGH_GRADIENT_ALT,
        dp=1.5,
        minDist=max(H, W),
        param1=300,
        param2=0.8,
        minRadius=rmin,
        maxRadius=rmax,
    )
    if found is None or len(found) == 0:
        return None
    x, y, r = (float(v) for v in found[0][0])
    return x + 0.5, y + 0.5, r  # (OpenCV puts pixel centres at integer coordinates)


def refine_ball(
    image: ArrayLike, ball: ArrayLike, *, search: float = 4.0, rays: int = 360, rounds: int = 3
) -> tuple[float, float, float]:
    """Sub-pixel circle on the ball's rim, starting from an estimate ``ball`` (cx, cy, r).

    Along ``rays`` radial lines the log-luminance profile is sampled every 0.1 px within
    ``search`` px of the rim; the rim point is the extremum of its derivative (the largest
    step, refined by a parabola through the three samples around it). A least-squares circle
    (Kasa 1976, then geometric Gauss-Newton) is fitted to those points; points over 3 median
    deviations off are dropped and the fit repeated, ``rounds`` times in all. Returns
    (cx, cy, r) in pixels.
    """
    gray = _log_gray(image)
    cx, cy, r = (float(v) for v in np.asarray(ball, dtype=np.float64).reshape(3))
    ang = np.linspace(0.0, 2.0 * np.pi, as_int("rays", rays, lo=8), endpoint=False)
    s = np.arange(-search, search + 1e-9, 0.1)
    for _ in range(as_int("rounds", rounds, lo=1)):
        rr = r + s[None, :]
        x = cx + np.cos(ang)[:, None] * rr
        y = cy + np.sin(ang)[:, None] * rr
        prof = ndimage.map_coordinates(gray, [y - 0.5, x - 0.5], order=3, mode="nearest")
        d = np.gradient(prof, axis=1)
        k = np.argmax(np.abs(d[:, 1:-1]), axis=1) + 1
        rows = np.arange(len(ang))
        d0, d1, d2 = (np.abs(d[rows, k + o]) for o in (-1, 0, 1))
        den = d0 - 2.0 * d1 + d2
        off = np.where(np.abs(den) > 1e-12, 0.5 * (d0 - d2) / np.where(den == 0, 1, den), 0.0)
        edge = r + s[k] + np.clip(off, -1.0, 1.0) * 0.1
        strength = d1
        px = cx + np.cos(ang) * edge
        py = cy + np.sin(ang) * edge
        keep = strength > 0.25 * np.median(strength)
        cx, cy, r = _fit_circle(px[keep], py[keep])
        dev = np.abs(np.hypot(px - cx, py - cy) - r)
        mad = float(np.median(dev[keep])) + 1e-6
        keep &= dev < 3.0 * 1.4826 * mad + 0.05
        cx, cy, r = _fit_circle(px[keep], py[keep])
    return cx, cy, r


def _fit_circle(x: F64, y: F64) -> tuple[float, float, float]:
    """Least-squares circle through points: algebraic (Kasa) start, geometric Gauss-Newton."""
    if x.size < 3:
        raise EnvshadeError("no mirror ball found: too few rim points")
    A = np.stack([x, y, np.ones_like(x)], axis=1)
    sol = np.linalg.lstsq(A, x * x + y * y, rcond=None)[0]
    cx, cy = 0.5 * sol[0], 0.5 * sol[1]
    r = float(np.sqrt(max(sol[2] + cx * cx + cy * cy, 0.0)))
    for _ in range(5):
        dx, dy = x - cx, y - cy
        dist = np.maximum(np.hypot(dx, dy), 1e-12)
        J = np.stack([-dx / dist, -dy / dist, -np.ones_like(x)], axis=1)
        step = np.linalg.lstsq(J, -(dist - r), rcond=None)[0]
        cx, cy, r = cx + step[0], cy + step[1], r + step[2]
    return float(cx), float(cy), float(r)


def find_ball(
    image: ArrayLike,
    *,
    min_radius: float | None = None,
    max_radius: float | None = None,
    refine: bool = True,
) -> tuple[float, float, float]:
    """Find the mirror ball in a photo: (cx, cy, r) in pixels (see the module docstring).

    image : (H, W) or (H, W, C) radiance (e.g. :func:`merge_exposures`) or 8-bit photo.
    The circle comes from OpenCV's gradient Hough transform (``cv2.HoughCircles`` with
    HOUGH_GRADIENT_ALT, on the log luminance; radii from ``min_radius``, default a tenth of
    the shorter side, to ``max_radius``, default half of it), then :func:`refine_ball` moves
    it to the rim at sub-pixel precision. Raises EnvshadeError when no circle is found.
    """
    gray = _log_gray(image)
    H, W = gray.shape
    lo = as_float("min_radius", min_radius, lo=1.0) if min_radius is not None else min(H, W) / 10
    hi = as_float("max_radius", max_radius, lo=lo) if max_radius is not None else min(H, W) / 2
    hit = _hough(gray, int(lo), int(np.ceil(hi)))
    if hit is None:
        raise EnvshadeError("no mirror ball found in the photos (give it with --ball X,Y,R)")
    if not refine:
        return hit
    cx, cy, r = refine_ball(gray if np.ndim(image) == 2 else image, hit)
    if not (lo * 0.9 <= r <= hi * 1.1) or np.hypot(cx - hit[0], cy - hit[1]) > 0.2 * hit[2]:
        return hit  # (the refinement wandered off: keep the detector's circle)
    return cx, cy, r


def unwrap_ball(image: ArrayLike, ball: ArrayLike, size: int | None = None) -> NDArray[np.float32]:
    """Crop and resample the ball to the mirror-ball layout (Debevec): (size, size, C) float32.

    image : (H, W, C) radiance; ball : (cx, cy, r) pixels. The photo is taken as an
    orthographic view of the ball (a distant camera, a long lens): texel (a, b) of the probe,
    a right and b up in [-1, 1], reads the photo at (cx + a r, cy - b r) bilinearly, so the
    probe's +Z is the direction back toward the camera (docs/conventions.md). Texels outside
    the disc are zero. size : default the ball's diameter in pixels, rounded to even.
    """
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = img[..., None]
    cx, cy, r = (float(v) for v in np.asarray(ball, dtype=np.float64).reshape(3))
    if not r > 0:
        raise EnvshadeError(f"ball radius must be positive, got {r}")
    n = as_int("size", size, lo=2) if size is not None else max(2, 2 * int(round(r)))
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    a, b = np.meshgrid(c, -c)
    inside = a * a + b * b <= 1.0
    x = cx + a * r - 0.5
    y = cy - b * r - 0.5
    out = np.empty((n, n, img.shape[2]), np.float32)
    for ch in range(img.shape[2]):
        out[..., ch] = ndimage.map_coordinates(img[..., ch], [y, x], order=1, mode="nearest")
    out[~inside] = 0.0
    return out


def ball_summary(ball: Any) -> str:
    """'cx, cy, r' with two decimals (for messages)."""
    return ", ".join(f"{float(v):.2f}" for v in ball)
