"""Merge a bracket of 8-bit photos into one radiance image (Debevec & Malik 1997, section 2.2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import EnvshadeError
from ..limits import check_memory
from .response import LEVELS, check_series, hat_weights

__all__ = ["merge_exposures"]


def merge_exposures(
    images: ArrayLike,
    exposures: ArrayLike,
    response: ArrayLike,
    *,
    clip_low: int = 2,
    clip_high: int = 253,
) -> NDArray[np.float32]:
    """Radiance (H, W, C) float32 from P aligned photos (P, H, W, C) uint8 and exposures (P,).

    response : the log inverse curve g (256, C) (:func:`recover_response`,
    :func:`standard_response`); the result is in the units exp(g) / exposure.
    Each pixel is the weighted mean of its exposures' linear estimates exp(g(z)) / t_j, with
    the hat weights w(z) of Debevec & Malik 1997 times t_j (a longer exposure of the same
    value has proportionally less quantisation and read noise relative to the radiance it
    stands for). On the synthetic brackets of tests/capture this gives 0.65 % median error
    where the paper's log-domain mean (OpenCV's MergeDebevec) gives 1.08 % with the same curve.
    Values at or below ``clip_low`` or at or above ``clip_high`` are clipped and ignored. A
    pixel clipped in every photo takes the estimate of the shortest exposure when bright (a
    lower bound: it was saturated even then) and of the longest when dark.
    """
    imgs, t = check_series(images, exposures)
    P, H, W, C = imgs.shape
    g = np.asarray(response, dtype=np.float64)
    if g.ndim == 1:
        g = g[:, None]
    if g.shape[0] != LEVELS or g.shape[1] not in (1, C):
        raise EnvshadeError(f"response must be ({LEVELS}, {C}), got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise EnvshadeError("response holds NaN or Inf values")
    g = np.broadcast_to(g, (LEVELS, C))
    check_memory(4 * H * W * C * 8, "merging the exposures")
    lin = np.exp(g).astype(np.float32)  # (256, C)
    wtab = hat_weights(np.arange(LEVELS), clip_low, clip_high).astype(np.float32)
    num = np.zeros((H, W, C), np.float32)
    den = np.zeros((H, W, C), np.float32)
    # w(z) t_j * exp(g(z)) / t_j = w(z) exp(g(z)): per channel, one lookup by the uint8 value
    wlin = np.ascontiguousarray((wtab[:, None] * lin).T)  # (C, 256)
    step = max(1, 65536 // max(W * C, 1))  # rows per block (kept in cache)
    for r0 in range(0, H, step):
        rows = slice(r0, r0 + step)
        for j in range(P):  # (loops over blocks, exposures and channels; never pixels)
            wt = wtab * np.float32(t[j])
            for c in range(C):
                z = imgs[j, rows, :, c]
                num[rows, :, c] += wlin[c][z]
                den[rows, :, c] += wt[z]
    out = np.empty((H, W, C), np.float32)
    ok = den > 0
    out[ok] = num[ok] / den[ok]
    if not ok.all():
        short, long_ = int(np.argmin(t)), int(np.argmax(t))
        bright = imgs[short] >= (LEVELS // 2)
        z = np.where(bright, imgs[short], imgs[long_])
        tt = np.where(bright, t[short], t[long_]).astype(np.float32)
        fallback = lin[z, np.arange(C)] / tt
        out[~ok] = fallback[~ok]
    return out
