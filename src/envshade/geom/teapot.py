"""The Utah teapot (Martin Newell, 1975): 32 bicubic Bézier patches, and its tessellation."""

from __future__ import annotations

import functools
from importlib import resources

import numpy as np
from numpy.typing import NDArray

from .mesh import Mesh
from .patches import orient_patches_outward, tessellate_patches

__all__ = ["teapot_patches", "teapot", "TEAPOT_GROUPS", "parse_patch_text"]

#: Patch index ranges of the teapot's parts (in the data file's order).
TEAPOT_GROUPS = {
    "rim": range(0, 4),
    "body": range(4, 12),
    "handle": range(12, 16),
    "spout": range(16, 20),
    "lid": range(20, 28),
    "bottom": range(28, 32),
}

# Z-up (the data) to Y-up (envshade): (x, y, z) -> (x, z, -y), a rotation of -90 deg about X.
_Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def parse_patch_text(
    text: str, name: str = "patch data"
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Parse the 'patches N / indices / vertices M / x y z' format: (N, 16) ints, (M, 3) floats."""
    lines = [ln.split("#", 1)[0].strip() for ln in text.splitlines()]
    lines = [ln for ln in lines if ln]
    head = lines[0].split()
    if len(head) != 2 or head[0] != "patches":
        raise ValueError(f"{name}: first line must be 'patches N'")
    npatch = int(head[1])
    idx = np.array(" ".join(lines[1 : 1 + npatch]).split(), dtype=np.int64).reshape(npatch, 16)
    vhead = lines[1 + npatch].split()
    if len(vhead) != 2 or vhead[0] != "vertices":
        raise ValueError(f"{name}: expected 'vertices M' after the patches")
    nv = int(vhead[1])
    pts = np.array(" ".join(lines[2 + npatch : 2 + npatch + nv]).split(), dtype=np.float64)
    return idx, pts.reshape(nv, 3)


@functools.lru_cache(maxsize=1)
def _teapot_data() -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    text = resources.files("envshade.data").joinpath("newell_teapot.txt").read_text()
    return parse_patch_text(text, "newell_teapot.txt")


def teapot_control_points() -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The raw data converted to Y-up: patch indices (32, 16) and control points (306, 3)."""
    idx, pts = _teapot_data()
    return idx.copy(), pts @ _Z_UP_TO_Y_UP.T


@functools.lru_cache(maxsize=1)
def _oriented() -> NDArray[np.float64]:
    idx, pts = teapot_control_points()
    patches = pts[idx].reshape(-1, 4, 4, 3)
    return orient_patches_outward(patches)


def teapot_patches() -> NDArray[np.float64]:
    """The 32 bicubic patches, Y-up, as control nets (32, 4, 4, 3).

    Each patch is oriented so that S_u x S_v points out of the teapot (some patches of the
    original data wind the other way; :func:`~envshade.geom.patches.orient_patches_outward`
    decides it with the generalised winding number).
    """
    return _oriented().copy()


def teapot(n: int = 16) -> Mesh:
    """The teapot as a welded triangle mesh with outward unit normals, (32 n^2 quads, split).

    n : grid cells per patch edge. Degenerate corners (lid knob, bottom centre) get their limit
    normal, so no normal is zero or NaN.
    """
    return tessellate_patches(teapot_patches(), n)
