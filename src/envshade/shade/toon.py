"""Toon shading: colour ramps, the course's toon formula and screen-space edges.

Twin of ``toon.frag`` and ``edges.frag``. The toon colour is c = e (d + s) with
e = edge_ramp(max(0, n . v)), d = diffuse_ramp(n . L), s = specular_ramp((n . h)^shininess),
h = normalize(L + v) (Blinn's half vector); every ramp is a W x 1 texture sampled like OpenGL
(clamp to edge, nearest or linear with texel centres at (i + 0.5) / W).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._util import dot, normalize

__all__ = ["ramp", "sample_ramp", "toon", "screen_edges", "edge_coverage"]


def ramp(stops: Sequence[Any], width: int | None = None) -> NDArray[np.float32]:
    """A (W, 3) colour ramp.

    stops : colours (each (3,)) for equal bands, W = number of colours unless ``width`` is
    given; or (position, colour) pairs with positions in [0, 1], interpolated linearly at the
    texel centres of a ``width``-texel ramp (default 256).
    """
    items = list(stops)
    if not items:
        raise ValueError("a ramp needs at least one colour stop")
    if all(isinstance(s, tuple) and len(s) == 2 and np.ndim(s[1]) == 1 for s in items):
        pos = np.array([float(p) for p, _ in items])
        col = np.array([np.asarray(c, np.float64) for _, c in items])
        order = np.argsort(pos, kind="stable")
        pos, col = pos[order], col[order]
        w = 256 if width is None else int(width)
        x = (np.arange(w) + 0.5) / w
        out = np.stack([np.interp(x, pos, col[:, k]) for k in range(3)], -1)
        return out.astype(np.float32)
    col = np.array([np.asarray(c, np.float64) for c in items]).reshape(len(items), 3)
    if width is None or width == len(col):
        return col.astype(np.float32)
    idx = np.minimum((np.arange(int(width)) * len(col)) // int(width), len(col) - 1)
    return col[idx].astype(np.float32)


def sample_ramp(table: ArrayLike, x: ArrayLike, filter: str = "nearest") -> NDArray[np.float64]:
    """OpenGL lookup of a (W, C) ramp at coordinates x (...) -> (..., C), clamp to edge."""
    t = np.asarray(table, np.float64)
    w = len(t)
    u = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    if filter == "nearest":
        return t[np.minimum(np.floor(u * w).astype(np.intp), w - 1)]
    if filter != "linear":
        raise ValueError(f"unknown ramp filter {filter!r}: use 'nearest' or 'linear'")
    p = u * w - 0.5
    i0 = np.floor(p)
    f = (p - i0)[..., None]
    i0 = i0.astype(np.intp)
    a = t[np.clip(i0, 0, w - 1)]
    b = t[np.clip(i0 + 1, 0, w - 1)]
    return a * (1.0 - f) + b * f


def toon(
    normals: ArrayLike,
    view_dirs: ArrayLike,
    light_dir: ArrayLike,
    diffuse_ramp: ArrayLike,
    specular_ramp: ArrayLike,
    edge_ramp: ArrayLike,
    shininess: float = 40.0,
    filter: str = "nearest",
) -> NDArray[np.float64]:
    """c = e (d + s), see the module docstring. normals, view_dirs (..., 3); light_dir (3,)."""
    n = normalize(normals)
    v = normalize(view_dirs)
    light = normalize(light_dir)
    h = normalize(light + v)
    e = sample_ramp(edge_ramp, np.maximum(dot(n, v), 0.0), filter)
    d = sample_ramp(diffuse_ramp, dot(n, light), filter)
    nh = np.maximum(dot(n, h), 0.0)
    s = sample_ramp(specular_ramp, nh**shininess, filter)
    return e * (d + s)


def screen_edges(
    normals: ArrayLike,
    depth: ArrayLike,
    covered: ArrayLike,
    positions: ArrayLike,
    width: int = 1,
    depth_threshold: float = 0.01,
    normal_threshold: float = 0.4,
) -> NDArray[np.bool_]:
    """Edge pixels of a G-buffer from occlusion steps and creases: (H, W) bool.

    normals (H, W, 3) unit, depth (H, W) eye-space distance along the view axis, covered
    (H, W) bool, positions (H, W, 3) (any frame that normals share). A pixel is an edge when,
    for one of its four neighbours ``width`` pixels away (clamped to the image), coverage
    differs, or both are covered and the plane distance max(|n_p . (P_q - P_p)|,
    |n_q . (P_p - P_q)|) exceeds ``depth_threshold`` min(depth_p, depth_q) (a step, however
    shallow; a smooth surface keeps its neighbours in its tangent plane, whatever the
    resolution), or 1 - n_p . n_q exceeds ``normal_threshold`` (a crease).
    """
    n = np.asarray(normals, np.float64)
    dep = np.asarray(depth, np.float64)
    pos = np.asarray(positions, np.float64)
    cov = np.asarray(covered, bool)
    h, w = cov.shape
    rows = np.arange(h)
    cols = np.arange(w)
    out = np.zeros((h, w), bool)
    k = max(1, int(width))
    for dy, dx in ((0, k), (0, -k), (k, 0), (-k, 0)):  # four neighbours, vectorized
        jj = np.clip(rows + dy, 0, h - 1)[:, None]
        ii = np.clip(cols + dx, 0, w - 1)[None, :]
        cq = cov[jj, ii]
        nq = n[jj, ii]
        d = pos[jj, ii] - pos
        plane = np.maximum(np.abs(dot(n, d)), np.abs(dot(nq, d)))
        both = cov & cq
        step = plane > depth_threshold * np.minimum(dep, dep[jj, ii])
        bend = (1.0 - dot(n, nq)) > normal_threshold
        out |= (cov != cq) | (both & (step | bend))
    return out


def edge_coverage(edges: ArrayLike, ss: int) -> NDArray[np.float64]:
    """Coverage (H, W) in [0, 1] of edge pixels found at ``ss`` times the resolution: the mean
    of each ss x ss block of the fine (H ss, W ss) mask (the alpha edges.frag draws)."""
    e = np.asarray(edges, np.float64)
    h, w = e.shape[0] // ss, e.shape[1] // ss
    return e[: h * ss, : w * ss].reshape(h, ss, w, ss).mean(axis=(1, 3))
