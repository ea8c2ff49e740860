"""Synthetic bracketed photos of a mirror ball, ray-traced in NumPy from a CC0 panorama.

The camera is orthographic (a distant camera with a long lens looking down -Z), so the ball's
image is exactly Debevec's mirror-ball layout: the view ray (0, 0, -1) reflects on the sphere's
normal n = (a, b, sqrt(1 - a^2 - b^2)). Outside the ball a textured backdrop. Every pixel
averages 3 x 3 sub-pixel rays (an anti-aliased rim), then exposure, noise, a known non-linear
response and 8-bit quantisation.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import numpy as np

from envshade.io import load_env
from tests.conftest import HDRI

#: Nominal shutter times of the bracket (what a camera writes in EXIF), two stops apart.
TIMES = (
    Fraction(1, 1000),
    Fraction(1, 250),
    Fraction(1, 60),
    Fraction(1, 15),
    Fraction(1, 4),
    Fraction(1, 1),
    Fraction(4, 1),
)
SHAPE = (300, 400)
BALL = (241.37, 131.81, 86.62)  # cx, cy, r in pixels (x right, y down, pixel centres at +0.5)
GAMMA = 0.42


def response_inverse(y: np.ndarray) -> np.ndarray:
    """The true camera's inverse curve: pixel value / 255 -> linear exposure (0..1)."""
    y = np.asarray(y, dtype=np.float64)
    u = y / (1.2 - 0.2 * y)
    return np.asarray(u ** (1.0 / GAMMA))


def response(x: np.ndarray) -> np.ndarray:
    """The true camera curve: linear exposure (clipped to 0..1) -> value in 0..1 (S-shaped)."""
    u = np.clip(x, 0.0, 1.0) ** GAMMA
    return np.asarray(1.2 * u / (1.0 + 0.2 * u))


@lru_cache(maxsize=4)
def env(name: str = "venice"):
    return load_env(HDRI / f"{name}.hdr")


def ball_directions(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World directions seen on the ball at normalised (a, b), and the inside mask."""
    r2 = a * a + b * b
    inside = r2 <= 1.0
    nz = np.sqrt(np.clip(1.0 - r2, 0.0, 1.0))
    d = np.stack([2 * nz * a, 2 * nz * b, 2 * nz * nz - 1.0], axis=-1)
    return d, inside


@dataclass
class Scene:
    radiance: np.ndarray  # (H, W, 3) float64, true radiance in units where t * L -> exposure
    ball: tuple[float, float, float]
    name: str


@lru_cache(maxsize=8)
def scene(name: str = "venice", ball: tuple[float, float, float] = BALL, yaw: float = 0.0) -> Scene:
    """True radiance of the photo (box-filtered 3 x 3 per pixel); the map is turned by ``yaw``
    (radiance from world d appears at R_y(-yaw) d: a camera turned by yaw about the ball)."""
    H, W = SHAPE
    cx, cy, r = ball
    ss = 3
    off = (np.arange(ss) + 0.5) / ss
    ys = (np.arange(H)[:, None] + off[None, :]).reshape(-1)
    xs = (np.arange(W)[:, None] + off[None, :]).reshape(-1)
    X, Y = np.meshgrid(xs, ys)
    a = (X - cx) / r
    b = -(Y - cy) / r
    d, inside = ball_directions(a, b)
    e = env(name)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    dw = d[inside] @ rot.T  # direction in the world = R_y(yaw) d_view
    lum = e.data[..., :3].mean(axis=-1)
    median = float(np.median(lum))
    img = np.empty(X.shape + (3,))
    img[inside] = e.sample(dw)[:, :3] / median
    tex = 0.35 + 0.25 * np.sin(X / 9.0) * np.cos(Y / 13.0) + 0.1 * ((X // 23 + Y // 17) % 2)
    img[~inside] = tex[~inside][:, None] * np.array([0.9, 1.0, 1.1])
    img = img.reshape(H, ss, W, ss, 3).mean(axis=(1, 3))
    return Scene(img, ball, name)


def photos(sc: Scene, times=TIMES, seed: int = 0, scale: float = 2.5) -> np.ndarray:
    """(P, H, W, 3) uint8 photos: exposure scale * t * L, noise, the curve, 8-bit rounding."""
    rng = np.random.default_rng(seed)
    out = []
    for t in times:
        x = sc.radiance * float(t) * scale
        x = x + np.sqrt(np.maximum(x, 0)) * 0.004 * rng.standard_normal(x.shape)
        y = response(x) * 255.0 + 0.4 * rng.standard_normal(x.shape)
        out.append(np.clip(np.round(y), 0, 255).astype(np.uint8))
    return np.stack(out)


def write_photos(folder: Path, imgs, times=TIMES, ext: str = ".jpg", exif=True, stops=None):
    """Write the photos with EXIF ExposureTime, FNumber and ISO; returns the paths.

    stops : optional (f_number, iso) per photo (default f/8, ISO 100)."""
    from PIL import Image, TiffImagePlugin

    paths = []
    for k, (img, t) in enumerate(zip(imgs, times, strict=True)):
        p = folder / f"shot{k}{ext}"
        im = Image.fromarray(img)
        kw = {}
        if exif:
            ex = Image.Exif()
            ifd = ex.get_ifd(0x8769)
            ifd[33434] = TiffImagePlugin.IFDRational(t.numerator, t.denominator)
            f_number, iso = stops[k] if stops else (8, 100)
            ifd[33437] = TiffImagePlugin.IFDRational(int(f_number * 10), 10)
            ifd[34855] = iso
            kw["exif"] = ex.tobytes()
        if ext == ".jpg":
            kw["quality"] = 97
        buf = io.BytesIO()
        im.save(buf, format="JPEG" if ext == ".jpg" else "PNG", **kw)
        p.write_bytes(buf.getvalue())
        paths.append(p)
    return paths
