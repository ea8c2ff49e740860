"""Two photos of one mirror ball from two directions, merged (Debevec's two-view probes).

Every mirror-ball photo misses what is straight behind the ball (its rim, -Z, is one point
stretched around the whole circle: poorly sampled) and shows the camera and photographer at
its centre (+Z). Debevec (Rendering with Natural Light, 1998) photographed the ball from two
directions 90 degrees apart and kept each view where the other is poor.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_float, as_int
from ..envmap import EnvMap, convert, make_env, rotation_matrix

__all__ = ["merge_views", "view_weight"]


def _smoothstep(e0: float, e1: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
    u = np.clip((x - e0) / (e1 - e0), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def view_weight(
    dirs: ArrayLike, blind: float = np.radians(35.0), camera: float = np.radians(12.0)
) -> NDArray[np.float64]:
    """Weight (...,) of a view's own directions (..., 3): 0 near -Z, small near +Z, else 1.

    Zero within ``blind`` radians of -Z (the stretched rim), rising smoothly to 1 by twice
    that; down to 0.01 within ``camera`` radians of +Z (where the camera is reflected).
    """
    d = np.asarray(dirs, dtype=np.float64)
    z = np.clip(d[..., 2], -1.0, 1.0)
    from_back = np.arccos(-z)
    from_front = np.arccos(z)
    w = _smoothstep(blind, 2.0 * blind, from_back)
    return w * (0.01 + 0.99 * _smoothstep(camera, 2.0 * camera, from_front))


def merge_views(
    probe_a: ArrayLike, probe_b: ArrayLike, angle: float, height: int | None = None
) -> EnvMap:
    """One lat-long map (H, 2H, C) from two mirror-ball probes of the same ball.

    probe_a, probe_b : (N, N, C) mirror-ball images (:func:`unwrap_ball`), the same exposure
    scale. View A defines the world frame; view B was photographed from a camera turned
    ``angle`` radians about +Y around the ball (its camera at (sin angle, 0, cos angle) in A's
    frame), so B's direction d is R_y(angle) d in A's frame. Each view is converted to lat-long
    (:func:`envshade.envmap.convert`, B with that rotation) and the two are blended with
    :func:`view_weight` of each view's own direction. height : default the probes' edge / 2.
    """
    a = make_env("mirrorball", probe_a)
    b = make_env("mirrorball", probe_b)
    ang = as_float("angle", angle)
    h = as_int("height", height, lo=2) if height is not None else max(2, a.size // 2)
    rot = rotation_matrix(ang, 0.0, 0.0)
    la = convert(a, "latlong", h)
    lb = convert(b, "latlong", h, rotation=rot)
    dirs = la.directions().reshape(h, 2 * h, 3)
    wa = view_weight(dirs)[..., None]
    wb = view_weight(dirs @ rot)[..., None]  # (R^T d: the direction in B's own frame)
    den = wa + wb
    data = np.where(
        den > 0, (wa * la.data + wb * lb.data) / np.maximum(den, 1e-12), 0.5 * (la.data + lb.data)
    )
    return make_env("latlong", data.astype(np.float32))
