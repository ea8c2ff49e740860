"""Backgrounds and coverage: what a rendered frame becomes on screen or in a file.

A frame rendered with a transparent background is premultiplied linear RGBA (H, W, 4): the
clear colour is 0, objects write alpha 1 and MSAA resolves alpha to the covered fraction of
each pixel. The tone map applies to rendered radiance only: a background colour is laid
under the tone-mapped frame in display space, so ``#ffffff`` comes out (255, 255, 255), and
under the linear frame for float outputs (EXR, HDR, TIFF), where it is stored as given.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._imaging import srgb_encode, tonemap
from ..errors import EnvshadeError

__all__ = ["BACKGROUND_WORDS", "parse_background", "composite_linear", "display_pixels"]

#: Background words besides colours: the environment, or transparent (alpha written).
BACKGROUND_WORDS = ("env", "none")


def parse_background(value: Any, what: str = "background") -> Any:
    """'env' (also True), 'none'/'transparent' (alpha), black (False/None) or a linear colour.

    Returns "env", "none" or an RGB triple; a bad word is an EnvshadeError naming ``what``.
    """
    from .params import parse_color

    if value is True:
        return "env"
    if value is None or value is False:
        return (0.0, 0.0, 0.0)
    if isinstance(value, str):
        s = value.strip().lower()
        if s == "env":
            return "env"
        if s in ("none", "transparent"):
            return "none"
        try:
            return parse_color(s, what)
        except EnvshadeError:
            raise EnvshadeError(
                f"{what} {value!r}: use env, none or a colour (#rrggbb, r,g,b, a name)"
            ) from None
    return parse_color(value, what)


def _unpremultiply(rgba: NDArray[np.float32]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    a = np.clip(rgba[..., 3:4], 0.0, 1.0)
    rgb = np.divide(rgba[..., :3], a, out=np.zeros_like(rgba[..., :3]), where=a > 0)
    return rgb, a


def composite_linear(rgba: ArrayLike, colour: ArrayLike) -> NDArray[np.float32]:
    """Premultiplied (H, W, 4) over a linear colour (3,): radiance (H, W, 3) float32."""
    x = np.asarray(rgba, np.float32)
    a = np.clip(x[..., 3:4], 0.0, 1.0)
    return (x[..., :3] + (1.0 - a) * np.asarray(colour, np.float32)).astype(np.float32)


def display_pixels(
    image: ArrayLike,
    background: Any = None,
    exposure: float = 0.0,
    operator: str = "aces",
) -> NDArray[np.uint8]:
    """8-bit sRGB pixels of a frame: (H, W, 3) radiance, or (H, W, 4) premultiplied RGBA.

    RGBA with ``background`` a linear colour: tone-mapped colour over that colour in display
    space, (H, W, 3); with ``background`` None: (H, W, 4) straight (unpremultiplied) RGBA,
    alpha stored linearly as PNG wants it. (H, W, 3) input: tone map and sRGB only.
    """
    x = np.asarray(image, np.float32)
    if x.shape[-1] == 3:
        return _encode(tonemap(x, exposure, operator))
    rgb, a = _unpremultiply(x)
    shown = tonemap(rgb, exposure, operator)
    if background is None:
        alpha = np.round(a * 255.0).astype(np.uint8)
        return np.concatenate([_encode(shown), alpha], axis=-1)
    under = np.clip(np.asarray(background, np.float32), 0.0, 1.0)
    return _encode(shown * a + (1.0 - a) * under)


def _encode(display_linear: NDArray[np.float32]) -> NDArray[np.uint8]:
    return np.round(srgb_encode(display_linear) * 255.0).astype(np.uint8)
