"""Pixel-level helpers used by every layer: exposure, tone mapping, sRGB, in-memory PNG.

No file I/O here; :mod:`envshade.io` re-exports these and adds the file formats.
"""

from __future__ import annotations

import struct
import zlib

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TONEMAPS", "tonemap", "srgb_encode", "srgb_decode", "to_uint8", "png_bytes"]

TONEMAPS = ("clamp", "reinhard", "aces")


def srgb_encode(linear: ArrayLike) -> NDArray[np.float32]:
    """Linear [0, 1] to sRGB-encoded [0, 1] (IEC 61966-2-1 piecewise curve)."""
    x = np.clip(np.asarray(linear, dtype=np.float32), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055).astype(
        np.float32
    )


def srgb_decode(encoded: ArrayLike) -> NDArray[np.float32]:
    """sRGB-encoded [0, 1] to linear [0, 1]."""
    x = np.asarray(encoded, dtype=np.float32)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4)).astype(np.float32)


def tonemap(image: ArrayLike, exposure: float = 0.0, operator: str = "aces") -> NDArray[np.float32]:
    """Linear radiance (..., C) to display-referred linear [0, 1].

    exposure : stops (EV); the image is multiplied by 2**exposure first.
    operator : ``clamp``; ``reinhard`` x/(1+x) (Reinhard et al. 2002, eq. 3); ``aces`` the
    Narkowicz 2015 fit of the ACES filmic curve.
    """
    x = np.asarray(image, dtype=np.float32) * np.float32(2.0**exposure)
    x = np.where(np.isfinite(x), np.maximum(x, 0.0), 0.0)
    if operator == "clamp":
        y = x
    elif operator == "reinhard":
        y = x / (1.0 + x)
    elif operator == "aces":
        y = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)
    else:
        raise ValueError(f"unknown tone map {operator!r}: use one of {', '.join(TONEMAPS)}")
    return np.clip(y, 0.0, 1.0).astype(np.float32)


def to_uint8(display_linear: ArrayLike) -> NDArray[np.uint8]:
    """Display-linear [0, 1] to sRGB-encoded 8-bit, rounded."""
    return np.round(srgb_encode(display_linear) * 255.0).astype(np.uint8)


def png_bytes(display_linear: ArrayLike) -> bytes:
    """Encode an (H, W), (H, W, 3) or (H, W, 4) display-linear image as PNG bytes (sRGB)."""
    a = to_uint8(display_linear)
    if a.ndim == 2:
        a = a[..., None]
    h, w, c = a.shape
    if c not in (1, 3, 4):
        a = a[..., :3] if c > 3 else np.repeat(a[..., :1], 3, axis=-1)
        c = a.shape[-1]
    colour_type = {1: 0, 3: 2, 4: 6}[c]
    raw = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * c)], axis=1).tobytes()

    def chunk(tag: bytes, data: bytes) -> bytes:
        body = tag + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
