"""Alignment of slightly shifted brackets: median threshold bitmaps (Ward 2003).

Ward, "Fast, Robust Image Registration for Compositing High Dynamic Range Photographs from
Hand-Held Exposures", Journal of Graphics Tools 8(2), 2003. Each photo becomes a bitmap of its
pixels above the median (which does not depend on the exposure), with an exclusion mask of
pixels near the median; the integer shift minimising the XOR of two bitmaps is found on an
image pyramid, one pixel of search per level.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_int
from .response import check_series

__all__ = ["align_exposures", "mtb_shifts", "shift_image"]


def _gray(img: NDArray[np.uint8]) -> NDArray[np.float64]:
    # Ward's grey: (54 R + 183 G + 19 B) / 256
    if img.shape[-1] >= 3:
        return (img[..., :3].astype(np.float64) @ np.array([54.0, 183.0, 19.0])) / 256.0
    return img[..., 0].astype(np.float64)


def _down(g: NDArray[np.float64]) -> NDArray[np.float64]:
    H, W = (g.shape[0] // 2) * 2, (g.shape[1] // 2) * 2
    g = g[:H, :W]
    return 0.25 * (g[0::2, 0::2] + g[1::2, 0::2] + g[0::2, 1::2] + g[1::2, 1::2])


def _bitmaps(g: NDArray[np.float64], noise: float) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    med = float(np.median(g))
    return g > med, np.abs(g - med) > noise


def _shift(a: NDArray[np.bool_], dy: int, dx: int) -> NDArray[np.bool_]:
    """a shifted by (dy, dx) with zero fill (content at (y, x) moves to (y + dy, x + dx))."""
    out = np.zeros_like(a)
    H, W = a.shape
    ys, yd = (slice(0, H - dy), slice(dy, H)) if dy >= 0 else (slice(-dy, H), slice(0, H + dy))
    xs, xd = (slice(0, W - dx), slice(dx, W)) if dx >= 0 else (slice(-dx, W), slice(0, W + dx))
    out[yd, xd] = a[ys, xs]
    return out


def mtb_shifts(
    reference: NDArray[np.float64], other: NDArray[np.float64], levels: int, noise: float = 4.0
) -> tuple[int, int]:
    """Shift (dy, dx) that moves grey image ``other`` onto ``reference`` (both (H, W))."""
    if levels > 0:
        dy, dx = mtb_shifts(_down(reference), _down(other), levels - 1, noise)
        dy, dx = 2 * dy, 2 * dx
    else:
        dy = dx = 0
    rb, re = _bitmaps(reference, noise)
    ob, oe = _bitmaps(other, noise)
    best = (np.inf, dy, dx)
    for ddy in (-1, 0, 1):
        for ddx in (-1, 0, 1):
            sy, sx = dy + ddy, dx + ddx
            diff = (rb ^ _shift(ob, sy, sx)) & re & _shift(oe, sy, sx)
            err = int(diff.sum())
            if err < best[0]:
                best = (err, sy, sx)
    return best[1], best[2]


def shift_image(image: ArrayLike, dy: int, dx: int) -> NDArray[np.uint8]:
    """(H, W, C) image moved by (dy, dx) pixels; the uncovered border repeats the edge."""
    img = np.asarray(image)
    H, W = img.shape[:2]
    yi = np.clip(np.arange(H) - dy, 0, H - 1)
    xi = np.clip(np.arange(W) - dx, 0, W - 1)
    return np.asarray(img[yi][:, xi])


def align_exposures(
    images: ArrayLike, exposures: ArrayLike, *, max_shift: int = 32
) -> tuple[NDArray[np.uint8], list[tuple[int, int]]]:
    """Align a bracket (P, H, W, C) uint8 onto its middle exposure (Ward 2003).

    Returns the aligned images (P, H, W, C) and each photo's integer shift (dy, dx), the
    middle one (0, 0); shifts up to about ``max_shift`` pixels are found (pyramid depth
    log2(max_shift)). Every photo is compared with the middle exposure directly.
    """
    imgs, t = check_series(images, exposures)
    levels = max(0, int(np.ceil(np.log2(max(as_int("max_shift", max_shift, lo=1), 1)))))
    order = np.argsort(t)
    ref = int(order[len(order) // 2])
    g_ref = _gray(imgs[ref])
    out = imgs.copy()
    shifts: list[tuple[int, int]] = []
    for j in range(imgs.shape[0]):
        if j == ref:
            shifts.append((0, 0))
            continue
        dy, dx = mtb_shifts(g_ref, _gray(imgs[j]), levels)
        shifts.append((dy, dx))
        out[j] = shift_image(imgs[j], dy, dx)
    return out, shifts
