"""py360convert (an independent implementation) as a peer oracle for lat-long <-> cube.

py360convert's faces are the views from inside the cube (F = -Z at the panorama's centre, R =
+X, B = +Z, L = -X, U = +Y, D = -Y); OpenGL face images are those views mirrored. So its side
faces are ours flipped left-right and U / D are ours flipped top-bottom.
"""

from __future__ import annotations

import numpy as np
import py360convert

from envshade.envmap import CubeMap, LatLongMap, convert

PEER_OF = {"F": (5, "lr"), "R": (0, "lr"), "B": (4, "lr"), "L": (1, "lr"), "U": (2, "ud"),
           "D": (3, "ud")}  # fmt: skip


def _env(h: int = 64) -> np.ndarray:
    d = LatLongMap(np.zeros((h, 2 * h, 3), np.float32)).directions()
    spot = np.exp((d @ np.array([0.48, 0.6, -0.64]) - 1) / 0.05)
    return (1.5 + d + 3 * spot[..., None]).astype(np.float32)


def _flip(a: np.ndarray, how: str) -> np.ndarray:
    return a[:, ::-1] if how == "lr" else a[::-1, :]


def test_latlong_to_cube_agrees_with_py360convert() -> None:
    img = _env()
    peer = py360convert.e2c(img, 32, mode="bilinear", cube_format="dict")
    ours = convert(LatLongMap(img), "cube", 32, antialias=False).data
    for key, (face, how) in PEER_OF.items():
        err = np.abs(_flip(ours[face], how) - peer[key])
        assert err.mean() < 0.02 and err.max() < 0.3, (key, err.mean(), err.max())


def test_cube_to_latlong_agrees_with_py360convert() -> None:
    img = _env()
    cube = convert(LatLongMap(img), "cube", 32).data
    faces = {key: np.ascontiguousarray(_flip(cube[f], how)) for key, (f, how) in PEER_OF.items()}
    peer = py360convert.c2e(faces, 64, 128, mode="bilinear", cube_format="dict")
    ours = convert(CubeMap(cube), "latlong", 64, antialias=False).data
    # Same picture (a flipped face or turned panorama would differ by ~1)...
    assert np.abs(ours - peer).mean() < 0.05
    # ...and ours is closer to the analytic map than the peer's (measured 0.0012 vs 0.024).
    assert np.abs(ours - img).mean() < 0.5 * np.abs(peer - img).mean()
