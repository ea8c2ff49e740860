"""The image ``envshade.render`` returns: linear radiance that Jupyter shows tone-mapped."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["RenderedImage"]


class RenderedImage(np.ndarray):
    """A float32 linear image that Jupyter shows tone-mapped (ACES, sRGB).

    (H, W, 3) radiance, or (H, W, 4) premultiplied RGBA for a transparent background. With a
    background colour, ``coverage`` (H, W, 4) keeps the frame before the colour was laid
    under it, so the preview shows the colour exactly (the tone map is for radiance only).
    """

    exposure: float = 0.0
    coverage: NDArray[np.float32] | None = None
    background: Any = None

    def _repr_png_(self) -> bytes:
        import io

        from PIL import Image

        from .compose import display_pixels

        under = getattr(self, "background", None)
        rgba = getattr(self, "coverage", None)
        frame = np.asarray(self) if rgba is None else rgba
        buf = io.BytesIO()
        pix = display_pixels(frame, under, getattr(self, "exposure", 0.0), "aces")
        Image.fromarray(pix).save(buf, format="PNG")
        return buf.getvalue()
