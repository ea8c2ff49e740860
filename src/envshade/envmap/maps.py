"""Environment-map containers: radiance images with their layout's direction maps."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .cube import cube_lookup, cube_solid_angles, cube_texel_directions
from .latlong import latlong_solid_angles, latlong_texel_directions, sample_latlong

__all__ = ["EnvMap", "LatLongMap", "CubeMap"]


@dataclass(frozen=True, eq=False)
class EnvMap:
    """Base class: ``data`` is linear RGB radiance, float32, in the layout's array shape."""

    data: NDArray[np.float32] = field(repr=False)
    layout = "abstract"

    def __post_init__(self) -> None:
        arr = np.ascontiguousarray(self.data, dtype=np.float32)
        arr.setflags(write=False)
        object.__setattr__(self, "data", arr)

    @property
    def channels(self) -> int:
        return int(self.data.shape[-1])

    def directions(self) -> NDArray[np.float64]:
        """Unit direction of every texel centre, shape ``data.shape[:-1] + (3,)``."""
        raise NotImplementedError

    def solid_angles(self) -> NDArray[np.float64]:
        """Solid angle (sr) of every texel, shape ``data.shape[:-1]``."""
        raise NotImplementedError

    def sample(self, dirs: ArrayLike, filter: str = "bilinear") -> NDArray[np.float32]:
        """Radiance in directions (..., 3) -> (..., C)."""
        raise NotImplementedError

    def power(self) -> NDArray[np.float64]:
        """Total power: integral of L over the sphere, (C,) in W/m^2-ish radiance units x sr."""
        w = self.solid_angles()
        return (w[..., None] * self.data).reshape(-1, self.channels).sum(axis=0, dtype=np.float64)

    def to_cube(self, size: int, supersample: int = 2) -> CubeMap:
        """Resample to an OpenGL cube of ``size``^2 faces; each texel averages ss x ss samples."""
        ss = max(1, int(supersample))
        c = (np.arange(size * ss) + 0.5) / (size * ss)
        t, s = np.meshgrid(c, c, indexing="ij")
        from .cube import cube_direction

        out = np.empty((6, size, size, self.channels), dtype=np.float32)
        for f in range(6):  # six faces, vectorized within each
            d = cube_direction(np.full(s.shape, f), s, t)
            v = self.sample(d, "bilinear").reshape(size, ss, size, ss, -1)
            out[f] = v.mean(axis=(1, 3))
        return CubeMap(out)

    def _repr_png_(self) -> bytes:
        from .._imaging import png_bytes, tonemap

        return png_bytes(tonemap(self.preview()))

    def preview(self) -> NDArray[np.float32]:
        """A displayable float image of the map (its own array for 2-D layouts)."""
        return self.data


@dataclass(frozen=True, eq=False)
class LatLongMap(EnvMap):
    """Equirectangular map, data (H, W, C); see :mod:`envshade.conventions`."""

    layout = "latlong"

    def directions(self) -> NDArray[np.float64]:
        h, w = self.data.shape[:2]
        return latlong_texel_directions(h, w)

    def solid_angles(self) -> NDArray[np.float64]:
        h, w = self.data.shape[:2]
        return latlong_solid_angles(h, w)

    def sample(self, dirs: ArrayLike, filter: str = "bilinear") -> NDArray[np.float32]:
        return sample_latlong(self.data, dirs, filter)


@dataclass(frozen=True, eq=False)
class CubeMap(EnvMap):
    """OpenGL cube map, data (6, N, N, C): [face, row (t), column (s)]."""

    layout = "cube"

    def __post_init__(self) -> None:
        super().__post_init__()
        if (
            self.data.ndim != 4
            or self.data.shape[0] != 6
            or self.data.shape[1] != self.data.shape[2]
        ):
            raise ValueError(f"a cube map is (6, N, N, C), got {self.data.shape}")

    @property
    def size(self) -> int:
        return int(self.data.shape[1])

    def directions(self) -> NDArray[np.float64]:
        return cube_texel_directions(self.size)

    def solid_angles(self) -> NDArray[np.float64]:
        return cube_solid_angles(self.size)

    def sample(self, dirs: ArrayLike, filter: str = "bilinear") -> NDArray[np.float32]:
        face, s, t = cube_lookup(dirs)
        n = self.size
        if filter == "nearest":
            i = np.minimum((s * n).astype(np.intp), n - 1)
            j = np.minimum((t * n).astype(np.intp), n - 1)
            return self.data[face, j, i]
        if filter != "bilinear":
            raise ValueError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
        # Bilinear within the face, clamped at its edges.
        x = np.clip(s * n - 0.5, 0, n - 1)
        y = np.clip(t * n - 0.5, 0, n - 1)
        x0 = np.minimum(np.floor(x).astype(np.intp), n - 2 if n > 1 else 0)
        y0 = np.minimum(np.floor(y).astype(np.intp), n - 2 if n > 1 else 0)
        x1 = np.minimum(x0 + 1, n - 1)
        y1 = np.minimum(y0 + 1, n - 1)
        fx = (x - x0)[..., None]
        fy = (y - y0)[..., None]
        d = self.data
        top = d[face, y0, x0] * (1 - fx) + d[face, y0, x1] * fx
        bot = d[face, y1, x0] * (1 - fx) + d[face, y1, x1] * fx
        return (top * (1 - fy) + bot * fy).astype(np.float32)

    def to_cube(self, size: int, supersample: int = 2) -> CubeMap:
        if size == self.size:
            return self
        return super().to_cube(size, supersample)

    def preview(self) -> NDArray[np.float32]:
        """Horizontal cross (4:3) view of the faces, black where there is no face."""
        n, c = self.size, self.channels
        img = np.zeros((3 * n, 4 * n, c), dtype=np.float32)
        # (face, cross row, cross column): -X +Z +X -Z across, +Y above and -Y below +Z. With
        # the OpenGL array order every shared edge lines up without flipping any face.
        slots = {0: (1, 2), 1: (1, 0), 2: (0, 1), 3: (2, 1), 4: (1, 1), 5: (1, 3)}
        for f, (r, q) in slots.items():
            img[r * n : (r + 1) * n, q * n : (q + 1) * n] = self.data[f]
        return img
