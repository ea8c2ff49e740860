"""Cameras: look-at view, perspective projection, orbit placement (+Y up, looking down -Z)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["look_at", "perspective", "Camera", "orbit_camera"]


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
