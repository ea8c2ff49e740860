"""Cameras: look-at view, perspective projection, orbit placement (+Y up, looking down -Z)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_array, as_float
from ..errors import EnvshadeError

__all__ = ["look_at", "perspective", "Camera", "orbit_camera"]


#: Exposure range in stops: 2^64 is far beyond any radiance, and 2^128 overflows float32.
MAX_STOPS = 64.0
#: Largest camera distance and target coordinate (world units).
MAX_EXTENT = 1e9


def check_orbit(
    azimuth: Any, elevation: Any, distance: Any = None
) -> tuple[float, float, float | None]:
    """Orbit angles in degrees (finite; elevation in -90..90) and an optional distance
    (finite, > 0), checked; a TypeError for non-numbers."""
    az = as_float("camera azimuth", azimuth)
    el = as_float("camera elevation", elevation, lo=-90.0, hi=90.0)
    if distance is None:
        return az, el, None
    return az, el, as_float("camera distance", distance, lo=0.0, hi=MAX_EXTENT, lo_open=True)


def look_at(
    eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 1.0, 0.0)
) -> NDArray[np.float64]:
    """World-to-camera 4x4 matrix: the camera at ``eye`` looks down its -Z toward ``target``."""
    e = np.asarray(eye, float)
    f = np.asarray(target, float) - e
    f /= np.linalg.norm(f)
    u = np.asarray(up, float)
    r = np.cross(f, u)
    if np.linalg.norm(r) < 1e-12:  # looking along up: pick any perpendicular right vector
        r = np.cross(f, [0.0, 0.0, 1.0] if abs(f[2]) < 0.9 else [1.0, 0.0, 0.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = r, u, -f
    m[:3, 3] = -m[:3, :3] @ e
    return m


def perspective(fov_y: float, aspect: float, near: float, far: float) -> NDArray[np.float64]:
    """OpenGL clip matrix (right-handed eye space, depth -1..1); fov_y in radians."""
    f = 1.0 / np.tan(fov_y / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


@dataclass(frozen=True)
class Camera:
    """A perspective camera. fov_y in radians; near/far in world units."""

    eye: tuple[float, float, float] = (0.0, 0.0, 5.0)
    target: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_y: float = np.radians(40.0)
    near: float = 0.05
    far: float = 100.0

    def __post_init__(self) -> None:
        for name in ("eye", "target", "up"):
            v = as_array(f"camera {name}", getattr(self, name), shape=(3,))
            object.__setattr__(self, name, tuple(float(x) for x in v))
        fov = as_float("camera fov_y", self.fov_y, lo=0.0, hi=np.pi, lo_open=True, hi_open=True)
        object.__setattr__(self, "fov_y", fov)
        near = as_float("camera near", self.near, lo=0.0, lo_open=True)
        far = as_float("camera far", self.far, lo=near, lo_open=True)
        object.__setattr__(self, "near", near)
        object.__setattr__(self, "far", far)
        if self.eye == self.target:
            raise EnvshadeError("camera eye and target must differ")
        if not any(self.up):
            raise EnvshadeError("camera up must not be zero")

    def view(self) -> NDArray[np.float64]:
        return look_at(self.eye, self.target, self.up)

    def projection(self, aspect: float) -> NDArray[np.float64]:
        return perspective(self.fov_y, aspect, self.near, self.far)


def orbit_camera(
    azimuth: float,
    elevation: float,
    distance: float,
    target: ArrayLike = (0.0, 0.0, 0.0),
    fov_y: float = np.radians(40.0),
) -> Camera:
    """Camera on a sphere around ``target`` (angles in radians).

    azimuth 0, elevation 0 puts it on +Z looking at the target with +Y up; positive azimuth
    moves it toward +X, positive elevation upward.
    """
    t = np.asarray(target, float)
    d = np.array(
        [
            np.sin(azimuth) * np.cos(elevation),
            np.sin(elevation),
            np.cos(azimuth) * np.cos(elevation),
        ]
    )
    eye = t + distance * d
    return Camera(
        tuple(eye.tolist()),  # type: ignore[arg-type]
        tuple(t.tolist()),  # type: ignore[arg-type]
        fov_y=fov_y,
        near=max(1e-3, distance * 0.01),
        far=distance * 20.0 + 10.0,
    )
