"""The float G-buffer: what every fragment shader sees, read back for the NumPy twins."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["GBuffer", "pixel_rays", "read_rgba"]


@dataclass
class GBuffer:
    """Float G-buffer of one view, row 0 at the top: what every fragment shader sees.

    position (H, W, 3) world; normal (H, W, 3) unit, facing the eye; view (H, W, 3) unit,
    surface to eye; depth (H, W) eye-space distance along the view axis; covered (H, W) bool;
    object (H, W) int, index of the object (-1: background); ray (H, W, 3) unit world
    direction of each pixel centre (for the background; None unless asked for);
    back_position, back_normal (H, W, 3) and back_covered (H, W): the nearest back faces
    (outward normals) when asked for; view_proj (4, 4): the matrix that drew the buffers.
    """

    position: NDArray[np.float32]
    normal: NDArray[np.float32]
    view: NDArray[np.float32]
    depth: NDArray[np.float32]
    covered: NDArray[np.bool_]
    object: NDArray[np.int64]
    ray: NDArray[np.float64] | None = field(default=None, repr=False)
    back_position: NDArray[np.float32] | None = field(default=None, repr=False)
    back_normal: NDArray[np.float32] | None = field(default=None, repr=False)
    back_covered: NDArray[np.bool_] | None = field(default=None, repr=False)
    view_proj: NDArray[np.float64] | None = field(default=None, repr=False)

    def pixels(self, mask: NDArray[np.bool_]) -> NDArray[np.intp]:
        """(n, 2) (column, row) of the pixels of ``mask``, in the order of ``a[mask]``."""
        rows, cols = np.nonzero(mask)
        return np.stack([cols, rows], -1)


def read_rgba(tex: Any, size: tuple[int, int]) -> NDArray[np.float32]:
    """A float RGBA texture as (H, W, 4), row 0 the first row drawn (the top)."""
    w, h = size
    return np.frombuffer(tex.read(), dtype=np.float32).reshape(h, w, 4)


def pixel_rays(view: NDArray[np.float64], proj: NDArray[np.float64], size: tuple[int, int]) -> Any:
    """Unit world directions (H, W, 3) through the pixel centres (the skybox's, in float64).

    proj : the unflipped projection; row 0 of the result is the top of the image.
    """
    w, h = size
    xs = (np.arange(w) + 0.5) / w * 2 - 1
    ys = 1 - (np.arange(h) + 0.5) / h * 2
    rot = np.eye(4)
    rot[:3, :3] = view[:3, :3]
    inv = np.linalg.inv(proj @ rot)
    ndc = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], 1.0, 1.0), -1)
    wv = ndc @ inv.T
    ray = wv[..., :3] / wv[..., 3:]
    return ray / np.linalg.norm(ray, axis=-1, keepdims=True)
