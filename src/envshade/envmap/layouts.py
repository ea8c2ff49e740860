"""Layout geometry: exact direction <-> texel maps, Jacobians and solid angles of every layout.

A layout stores texels on ``P`` planes of ``H x W`` texels (``P = 6`` for the cube, 1 for the
rest). Continuous texel coordinates ``(x, y)`` run along columns and rows of a plane with texel
``(j, i)`` covering ``[i, i+1) x [j, j+1)``, so its centre is ``(i + 0.5, j + 0.5)``. Every
layout defines

* ``texel_to_dir(p, x, y, shape) -> (dirs, valid)``: unit direction at continuous coordinates;
* ``dir_to_texel(dirs, shape) -> (p, x, y)``: the inverse;
* ``jacobian(p, x, y, shape)``: solid angle per unit texel area (sr / texel^2), 0 off the map;
* ``solid_angles(shape)``: the solid angle of every texel, (P, H, W), 0 where there is no data;
* ``pad_table(shape)``: for seamless bilinear filtering, the flat index of the texel that lies
  one step beyond each edge, (P, H + 2, W + 2) with -1 for "no data" and -2 for a cube corner.

The conventions are those of :mod:`envshade.conventions`; the disc-shaped and octahedral
layouts follow Debevec's probe orientation (image centre +Z, image up +Y, image right +X).

Layouts (``size`` is the argument of :func:`envshade.envmap.convert`):

``latlong``    (H, 2H), size = H. Exact solid angles.
``cube``       (6, N, N) OpenGL faces, size = N. Exact solid angles (closed form per texel).
``mirrorball`` (N, N) orthographic view of a mirror sphere: the normal at image point (a, b) is
               (a, b, sqrt(1 - a^2 - b^2)) and the direction seen there is the reflection of
               the view ray -Z. The map is equal-area: d omega = 4 dA, so every texel inside
               the disc has the solid angle 16 / N^2.
``spheremap``  (N, N) OpenGL GL_SPHERE_MAP: the same projection as ``mirrorball`` but with row
               j at t = (j + 0.5) / N counted upwards (t = 0 is the first row glTexImage2D
               uploads), i.e. the mirror ball flipped vertically.
``angular``    (N, N) Debevec's angular map: the radius r = theta / pi is proportional to the
               angle theta from +Z. d omega = pi^2 sin(theta) / theta dA.
``paraboloid`` (N, 2N) dual paraboloid (Heidrich & Seidel 1998): the left square holds the
               hemisphere z >= 0 with (a, b) = (x, y) / (1 + z); the right square holds z < 0
               seen after a half turn about +Y, (a, b) = (-x, y) / (1 - z).
               d omega = 4 / (1 + a^2 + b^2)^2 dA.
``octahedral`` (N, N) octahedral map (Engelhardt & Dachsbacher 2008; Cigolle et al. 2014):
               p = d / |d|_1; the upper half z >= 0 is the inner diamond (a, b) = (p_x, p_y),
               the lower half folds into the corners. d omega = dA / |p|^3 on the octahedron.

The solid angles of the disc and octahedral layouts integrate the Jacobian over each texel with
4 x 4 midpoint sub-samples (16 x 16 for texels cut by a disc's rim); a texel belongs to the
disc when its centre does, and the slivers of the disc in texels whose centre lies outside
are added to the nearest texel inside, so the footprints tile the sphere. Measured sums differ
from 4 pi by under 1e-4 (octahedral under 1e-8) for N = 16 .. 256.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from ..conventions import latlong_dir_to_uv, latlong_uv_to_dir
from ..errors import EnvshadeError
from .cube import cube_direction, cube_lookup, cube_solid_angles
from .latlong import latlong_solid_angles

__all__ = [
    "Layout",
    "LAYOUTS",
    "IMAGE_LAYOUTS",
    "CUBE_FILE_LAYOUTS",
    "ALL_LAYOUTS",
    "get_layout",
]

F64 = NDArray[np.float64]
#: Pad-table markers: cube corner (mean of three texels), lat-long poles (mean of a row).
CORNER, POLE_N, POLE_S = -2, -3, -4
Shape = tuple[int, int, int]
#: Sub-samples per texel edge used to integrate Jacobians.
_SUB = 4
#: Sub-samples per texel edge for texels cut by a disc's rim.
_RIM = 16


def norm3(d: F64) -> F64:
    """Lengths of vectors (..., 3) (three times faster than np.linalg.norm(d, axis=-1) on
    large arrays: no reduction along the short last axis)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.sqrt(x * x + y * y + z * z)


class Layout:
    """Geometry of one layout family; stateless, methods take the plane shape (P, H, W)."""

    name = "abstract"
    planes = 1
    #: True where some texels hold no data (outside a disc).
    masked = False
    #: Whether the solid angles are symmetric under both flips of the plane (x -> W - x,
    #: y -> H - y): they are then integrated over one quadrant and mirrored.
    mirrored = False

    # -- shapes ----------------------------------------------------------------------------
    def shape(self, size: int) -> Shape:
        """Plane shape (P, H, W) for the ``size`` argument of convert."""
        return (1, size, size)

    def size_of(self, shape: Shape) -> int:
        """Inverse of :meth:`shape`."""
        return int(shape[1])

    def array_shape(self, shape: Shape) -> tuple[int, ...]:
        """Shape of the data array without channels: (H, W) or (6, N, N)."""
        return (shape[1], shape[2]) if self.planes == 1 else tuple(shape)

    def check_shape(self, shape: Shape) -> None:
        """Raise ValueError if (P, H, W) is not a valid plane shape of this layout."""
        if shape[0] != self.planes or shape[1] < 1 or shape[2] < 1:
            raise EnvshadeError(f"{self.name}: bad shape {shape}")
        if self.shape(self.size_of(shape)) != tuple(shape):
            raise EnvshadeError(
                f"{self.name} maps are {self._aspect_text()}, got {shape[2]}x{shape[1]}"
            )

    def _aspect_text(self) -> str:
        return "square (N x N)"

    # -- geometry (override) ---------------------------------------------------------------
    def texel_to_dir(
        self, p: NDArray[np.intp], x: F64, y: F64, shape: Shape
    ) -> tuple[F64, NDArray]:
        raise NotImplementedError

    def dir_to_texel(self, dirs: F64, shape: Shape) -> tuple[NDArray[np.intp], F64, F64]:
        raise NotImplementedError

    def jacobian(self, p: NDArray[np.intp], x: F64, y: F64, shape: Shape) -> F64:
        raise NotImplementedError

    def inside(self, p: NDArray[np.intp], x: F64, y: F64, shape: Shape) -> NDArray[np.bool_]:
        """Whether points (x, y) of plane p hold data: texel_to_dir's mask (layouts with a
        disc override it with the cheap test alone)."""
        return np.asarray(self.texel_to_dir(p, x, y, shape)[1], bool)

    # -- derived, cached -------------------------------------------------------------------
    def centres(self, shape: Shape) -> tuple[NDArray[np.intp], F64, F64]:
        """Plane index and centre coordinates of every texel, each (P, H, W)."""
        P, H, W = shape
        p, y, x = np.meshgrid(np.arange(P), np.arange(H) + 0.5, np.arange(W) + 0.5, indexing="ij")
        return p.astype(np.intp), x, y

    def texel_directions(self, shape: Shape) -> F64:
        """Unit directions of every texel centre, (P, H, W, 3) (finite also where masked)."""
        return _texel_directions(self, tuple(shape))[0]

    def valid(self, shape: Shape) -> NDArray[np.bool_]:
        """(P, H, W) bool: texels that hold data."""
        if not self.masked:
            return _all_valid(tuple(shape))
        return _texel_directions(self, tuple(shape))[1]

    def solid_angles(self, shape: Shape) -> F64:
        """Solid angle (sr) of every texel, (P, H, W); 0 where masked."""
        return _solid_angles(self, tuple(shape))

    def pad_table(self, shape: Shape) -> NDArray[np.int64]:
        """Flat texel index of each texel and of its neighbours beyond the edges.

        (P, H + 2, W + 2) int64: entry [p, j + 1, i + 1] is the texel that bilinear filtering
        reads at (p, j, i), i and j in -1..H (W); -1 means no data there, CORNER (-2) a cube
        corner, POLE_N / POLE_S (-3 / -4) a lat-long pole.
        """
        return _pad_table(self, tuple(shape))

    def pad_ring(self, shape: Shape) -> tuple[NDArray[np.int64], ...]:
        """The border ring of :meth:`pad_table`, without the interior: its rows -1 and H,
        (P, W + 2) each, then its columns -1 and W between them, (P, H) each."""
        return _pad_ring(self, tuple(shape))

    def _ring(self, shape: Shape) -> tuple[NDArray[np.int64], ...]:
        t = self.pad_table(shape)
        return t[:, 0], t[:, -1], t[:, 1:-1, 0], t[:, 1:-1, -1]

    def nearest_valid(self, shape: Shape) -> NDArray[np.int64]:
        """(P, H + 2, W + 2) flat index of the nearest texel holding data (for fallbacks)."""
        return _nearest_valid(self, tuple(shape))

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Default: the plane itself, nothing beyond its edges, masked texels are -1.
        P, H, W = shape
        table = np.full((P, H + 2, W + 2), -1, dtype=np.int64)
        idx = np.arange(P * H * W, dtype=np.int64).reshape(P, H, W)
        table[:, 1:-1, 1:-1] = np.where(self.valid(shape), idx, -1)
        return table

    def _solid(self, shape: Shape) -> F64:
        # Midpoint rule with _SUB x _SUB sub-samples per texel. For masked layouts, texels
        # cut by the rim are integrated with _RIM x _RIM sub-samples, and the part of the disc
        # that falls in texels whose centre lies outside goes to the nearest texel with data,
        # so the footprints tile the disc and the sum is the integral over the sphere.
        acc = self._integrate(shape, None, _SUB)
        if not self.masked:
            return acc
        from scipy.ndimage import binary_dilation

        inside = self._integrate(shape, None, _SUB, count=True)
        rim = binary_dilation((inside > 0) & (inside < 1), iterations=1)
        if rim.any():
            acc[rim] = self._integrate(shape, rim, _RIM)[rim]
        valid = self.valid(shape)
        out = np.where(valid, acc, 0.0)
        lost = (~valid) & (acc > 0)
        if lost.any():
            near = self.nearest_valid(shape)[:, 1:-1, 1:-1][lost]
            np.add.at(out.reshape(-1), near, acc[lost])
            if self.mirrored:
                # The nearest texel breaks ties one way; the mean of the four mirror images
                # keeps the sum and makes the map symmetric, as the symmetric resampling
                # plans assume (the valid texels are symmetric: no centre lies on the rim).
                out = 0.5 * (out + out[:, ::-1])
                out = 0.5 * (out + out[:, :, ::-1])
        return out

    def _integrate(
        self, shape: Shape, where: NDArray[np.bool_] | None, k: int, count: bool = False
    ) -> F64:
        """(P, H, W): the mean of the Jacobian (or, with ``count``, of :meth:`inside`) over
        k x k sub-samples of each texel (of those in ``where``; 0 elsewhere). Layouts whose
        solid angles are ``mirrored`` integrate one quadrant of the plane and mirror it."""
        P, H, W = shape
        todo = np.ones(shape, bool) if where is None else where.copy()
        h2, w2 = (H + 1) // 2, (W + 1) // 2
        if self.mirrored:
            todo[:, h2:] = False
            todo[:, :, w2:] = False
        p, x, y = self.centres(shape)
        p, x, y = p[todo], x[todo], y[todo]
        off = (np.arange(k) + 0.5) / k - 0.5
        acc = np.zeros(p.shape)
        for oy in off:
            for ox in off:
                if count:
                    acc += self.inside(p, x + ox, y + oy, shape)
                else:
                    acc += self.jacobian(p, x + ox, y + oy, shape)
        out = np.zeros(shape)
        out[todo] = acc / (k * k)
        if self.mirrored:
            # The mirrors x -> W - x and y -> H - y (odd sizes share the middle column / row).
            out[:, :h2, W - w2 :] = out[:, :h2, :w2][:, :, ::-1]
            out[:, H - h2 :] = out[:, :h2][:, ::-1]
        return out


@functools.lru_cache(maxsize=32)
def _texel_directions(layout: Layout, shape: Shape) -> tuple[F64, NDArray[np.bool_]]:
    p, x, y = layout.centres(shape)
    d, ok = layout.texel_to_dir(p, x, y, shape)
    d.setflags(write=False)
    ok = np.asarray(ok, dtype=bool)
    ok.setflags(write=False)
    return d, ok


@functools.lru_cache(maxsize=32)
def _all_valid(shape: Shape) -> NDArray[np.bool_]:
    ok = np.ones(shape, bool)
    ok.setflags(write=False)
    return ok


@functools.lru_cache(maxsize=32)
def _solid_angles(layout: Layout, shape: Shape) -> F64:
    w = layout._solid(shape)
    w.setflags(write=False)
    return w


@functools.lru_cache(maxsize=32)
def _pad_table(layout: Layout, shape: Shape) -> NDArray[np.int64]:
    t = layout._pad(shape)
    t.setflags(write=False)
    return t


@functools.lru_cache(maxsize=32)
def _pad_ring(layout: Layout, shape: Shape) -> tuple[NDArray[np.int64], ...]:
    ring = tuple(np.array(r, np.int64) for r in layout._ring(shape))
    for r in ring:
        r.setflags(write=False)
    return ring


@functools.lru_cache(maxsize=32)
def _nearest_valid(layout: Layout, shape: Shape) -> NDArray[np.int64]:
    from scipy.ndimage import distance_transform_edt

    table = layout.pad_table(shape)
    out = np.empty_like(table)
    for p in range(shape[0]):
        t = table[p]
        if (t >= 0).all():
            out[p] = t
            continue
        _, (jj, ii) = distance_transform_edt(t < 0, return_indices=True)
        out[p] = t[jj, ii]
    out.setflags(write=False)
    return out


# --------------------------------------------------------------------------------------------
class LatLongLayout(Layout):
    """Equirectangular; see :mod:`envshade.conventions`."""

    name = "latlong"

    def shape(self, size: int) -> Shape:
        return (1, size, 2 * size)

    def check_shape(self, shape: Shape) -> None:
        # Any H x W is a valid lat-long grid (2:1 is only the usual aspect).
        if shape[0] != 1 or shape[1] < 1 or shape[2] < 1:
            raise EnvshadeError(f"latlong: bad shape {shape}")

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        d = latlong_uv_to_dir(x / W, y / H)
        return d, np.ones(d.shape[:-1], bool)

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        u, v = latlong_dir_to_uv(dirs)
        return np.zeros(u.shape, np.intp), u * W, v * H

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        return (2.0 * np.pi / W) * (np.pi / H) * np.abs(np.sin(np.pi * y / H))

    def _solid(self, shape: Shape) -> F64:
        _, H, W = shape
        return latlong_solid_angles(H, W)[None]

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Wrap in u. Beyond the first (last) row lies the pole: POLE_N (POLE_S) stands for the
        # pole value, the mean of that row, which the sampler interpolates towards linearly
        # between the row's centres and the pole, so sampling is continuous over the poles.
        _, H, W = shape
        jj = np.arange(-1, H + 1)[:, None]
        ii = np.arange(-1, W + 1)[None, :] % W
        table = (np.clip(jj, 0, H - 1) * W + ii).astype(np.int64)
        table[0, :] = POLE_N
        table[-1, :] = POLE_S
        return table[None]


class CubeLayout(Layout):
    """OpenGL cube map (6, N, N); see :mod:`envshade.conventions`."""

    name = "cube"
    planes = 6

    def shape(self, size: int) -> Shape:
        return (6, size, size)

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        # d = sc * A[f] + tc * B[f] + C[f], the OpenGL table inverted (see cube_face_direction)
        n = shape[1]
        p = np.asarray(p, dtype=np.intp)
        sc = 2.0 * np.asarray(x, float) / n - 1.0
        tc = 2.0 * np.asarray(y, float) / n - 1.0
        abc = _cube_basis()
        inv = 1.0 / np.sqrt(1.0 + sc * sc + tc * tc)
        comps = [
            (
                sc * np.take(abc[:, 0, c], p)
                + tc * np.take(abc[:, 1, c], p)
                + np.take(abc[:, 2, c], p)
            )
            * inv
            for c in range(3)
        ]
        d = np.stack(comps, axis=-1)
        return d, np.ones(d.shape[:-1], bool)

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        n = shape[1]
        f, s, t = cube_lookup(dirs)
        return f, s * n, t * n

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        n = shape[1]
        sc = 2.0 * x / n - 1.0
        tc = 2.0 * y / n - 1.0
        return (4.0 / (n * n)) / (1.0 + sc * sc + tc * tc) ** 1.5

    def _solid(self, shape: Shape) -> F64:
        return cube_solid_angles(shape[1])

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        n = shape[1]
        table = np.empty((6, n + 2, n + 2), np.int64)
        table[:, 1:-1, 1:-1] = np.arange(6 * n * n, dtype=np.int64).reshape(6, n, n)
        top, bottom, left, right = self.pad_ring(shape)
        table[:, 0], table[:, -1], table[:, 1:-1, 0], table[:, 1:-1, -1] = top, bottom, left, right
        return table

    def _ring(self, shape: Shape) -> tuple[NDArray[np.int64], ...]:
        # Beyond an edge: the texel of the adjacent face that touches this one, found by
        # stepping a hair across the edge (GL_TEXTURE_CUBE_MAP_SEAMLESS). Corners (where three
        # faces meet and no fourth texel exists) are -2: the sampler averages the other three.
        n = shape[1]
        k = np.arange(-1, n + 1)
        ring_j = np.concatenate([np.full(n + 2, -1), np.full(n + 2, n), k[1:-1], k[1:-1]])
        ring_i = np.concatenate([k, k, np.full(n, -1), np.full(n, n)])
        f = np.repeat(np.arange(6), len(ring_j))
        jj = np.tile(ring_j, 6)
        ii = np.tile(ring_i, 6)
        eps = 1e-7
        s = np.where(ii < 0, -eps, np.where(ii >= n, 1 + eps, (ii + 0.5) / n))
        t = np.where(jj < 0, -eps, np.where(jj >= n, 1 + eps, (jj + 0.5) / n))
        d = cube_direction(f, s, t)
        f2, s2, t2 = cube_lookup(d)
        i2 = np.clip((s2 * n).astype(np.int64), 0, n - 1)
        j2 = np.clip((t2 * n).astype(np.int64), 0, n - 1)
        corner = ((ii < 0) | (ii >= n)) & ((jj < 0) | (jj >= n))
        ring = np.where(corner, CORNER, (f2 * n + j2) * n + i2).reshape(6, -1)
        cut = np.cumsum([n + 2, n + 2, n])
        top, bottom, left, right = np.split(ring, cut, axis=1)
        return top, bottom, left, right


@functools.cache
def _cube_basis() -> F64:
    """(6, 3, 3): for face f, the directions of sc, of tc, and of the face centre."""
    from ..conventions import cube_face_direction

    f = np.arange(6)
    c = cube_face_direction(f, 0.0, 0.0)
    a = cube_face_direction(f, 1.0, 0.0) - c
    b = cube_face_direction(f, 0.0, 1.0) - c
    return np.stack([a, b, c], axis=1)


class _Square(Layout):
    """Layouts on one square image addressed by (a, b) in [-1, 1]^2, a right, b up."""

    flip_rows = False  # True: row 0 is b = -1 (GL t up)

    def _ab(self, x: F64, y: F64, shape: Shape) -> tuple[F64, F64]:
        _, H, W = shape
        a = 2.0 * x / W - 1.0
        b = 2.0 * y / H - 1.0
        return a, (b if self.flip_rows else -b)

    def _xy(self, a: F64, b: F64, shape: Shape) -> tuple[F64, F64]:
        _, H, W = shape
        if not self.flip_rows:
            b = -b
        return (a + 1.0) * 0.5 * W, (b + 1.0) * 0.5 * H

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b = self._ab(np.asarray(x, float), np.asarray(y, float), shape)
        return self.ab_to_dir(a, b)

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        d = np.asarray(dirs, dtype=np.float64)
        d = d / np.maximum(norm3(d)[..., None], 1e-300)
        a, b = self.dir_to_ab(d)
        x, y = self._xy(a, b, shape)
        return np.zeros(x.shape, np.intp), x, y

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        a, b = self._ab(np.asarray(x, float), np.asarray(y, float), shape)
        return self.ab_jacobian(a, b) * (4.0 / (W * H))

    def inside(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b = self._ab(np.asarray(x, float), np.asarray(y, float), shape)
        return self.ab_inside(a, b)

    def ab_inside(self, a: F64, b: F64) -> NDArray[np.bool_]:
        """ab_to_dir's mask of (a, b)."""
        return np.asarray(self.ab_to_dir(a, b)[1], bool)

    # (a, b) versions
    def ab_to_dir(self, a: F64, b: F64) -> tuple[F64, NDArray[np.bool_]]:
        raise NotImplementedError

    def dir_to_ab(self, d: F64) -> tuple[F64, F64]:
        raise NotImplementedError

    def ab_jacobian(self, a: F64, b: F64) -> F64:
        raise NotImplementedError


class MirrorBallLayout(_Square):
    """Orthographic view of a mirror sphere (Debevec): centre +Z, rim -Z."""

    name = "mirrorball"
    masked = True
    mirrored = True  # (the Jacobian depends on the radius only)

    def ab_to_dir(self, a, b):  # type: ignore[no-untyped-def]
        r2 = a * a + b * b
        ok = r2 <= 1.0
        r2c = np.minimum(r2, 1.0)
        scale = np.where(r2 > 1.0, 1.0 / np.sqrt(np.maximum(r2, 1e-300)), 1.0)
        a, b = a * scale, b * scale
        nz = np.sqrt(1.0 - r2c)
        d = np.stack([2.0 * nz * a, 2.0 * nz * b, 2.0 * nz * nz - 1.0], axis=-1)
        return d, ok

    def dir_to_ab(self, d):  # type: ignore[no-untyped-def]
        h = d + np.array([0.0, 0.0, 1.0])
        n = norm3(h)
        back = n < 1e-12  # exactly -Z: the whole rim; pick its top point
        n = np.where(back, 1.0, n)
        a = np.where(back, 0.0, h[..., 0] / n)
        b = np.where(back, 1.0, h[..., 1] / n)
        return a, b

    def ab_jacobian(self, a, b):  # type: ignore[no-untyped-def]
        return np.where(a * a + b * b <= 1.0, 4.0, 0.0)

    def ab_inside(self, a, b):  # type: ignore[no-untyped-def]
        return a * a + b * b <= 1.0  # (as in ab_to_dir)


class SphereMapLayout(MirrorBallLayout):
    """OpenGL GL_SPHERE_MAP: the mirror ball with rows counted upwards (t = 0 first)."""

    name = "spheremap"
    flip_rows = True


class AngularLayout(_Square):
    """Debevec's angular map: r = theta / pi."""

    name = "angular"
    masked = True
    mirrored = True  # (the Jacobian depends on the radius only)

    def ab_to_dir(self, a, b):  # type: ignore[no-untyped-def]
        r = np.sqrt(a * a + b * b)
        ok = r <= 1.0
        theta = np.pi * np.minimum(r, 1.0)
        k = np.where(r > 1e-12, np.sin(theta) / np.maximum(r, 1e-300), np.pi)
        return np.stack([k * a, k * b, np.cos(theta)], axis=-1), ok

    def dir_to_ab(self, d):  # type: ignore[no-untyped-def]
        theta = np.arccos(np.clip(d[..., 2], -1.0, 1.0))
        rho = np.hypot(d[..., 0], d[..., 1])
        r = theta / np.pi
        k = np.where(rho > 1e-300, r / np.maximum(rho, 1e-300), 0.0)
        back = (rho <= 1e-300) & (d[..., 2] < 0)
        return np.where(back, 0.0, k * d[..., 0]), np.where(back, 1.0, k * d[..., 1])

    def ab_jacobian(self, a, b):  # type: ignore[no-untyped-def]
        r = np.sqrt(a * a + b * b)
        theta = np.pi * r
        j = np.where(r > 1e-12, np.pi * np.sin(theta) / np.maximum(r, 1e-300), np.pi * np.pi)
        return np.where(r <= 1.0, np.maximum(j, 0.0), 0.0)

    def ab_inside(self, a, b):  # type: ignore[no-untyped-def]
        return np.sqrt(a * a + b * b) <= 1.0  # (as in ab_to_dir)


class OctahedralLayout(_Square):
    """Octahedral map: centre +Z, corners -Z, right +X, up +Y."""

    name = "octahedral"
    mirrored = True  # (the Jacobian depends on |a| and |b| only)

    def ab_to_dir(self, a, b):  # type: ignore[no-untyped-def]
        z = 1.0 - np.abs(a) - np.abs(b)
        lower = z < 0
        sa = np.where(a >= 0, 1.0, -1.0)
        sb = np.where(b >= 0, 1.0, -1.0)
        x = np.where(lower, (1.0 - np.abs(b)) * sa, a)
        y = np.where(lower, (1.0 - np.abs(a)) * sb, b)
        p = np.stack([x, y, z], axis=-1)
        return p / norm3(p)[..., None], np.ones(z.shape, bool)

    def dir_to_ab(self, d):  # type: ignore[no-untyped-def]
        p = d / np.sum(np.abs(d), axis=-1, keepdims=True)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        lower = z < 0
        sx = np.where(x >= 0, 1.0, -1.0)
        sy = np.where(y >= 0, 1.0, -1.0)
        a = np.where(lower, (1.0 - np.abs(y)) * sx, x)
        b = np.where(lower, (1.0 - np.abs(x)) * sy, y)
        return a, b

    def ab_jacobian(self, a, b):  # type: ignore[no-untyped-def]
        # Point on the octahedron |x| + |y| + |z| = 1 over the image point; the unfolding is
        # area-preserving and d omega = dA_xy / |p|^3.
        z = 1.0 - np.abs(a) - np.abs(b)
        lower = z < 0
        x = np.where(lower, 1.0 - np.abs(b), a)
        y = np.where(lower, 1.0 - np.abs(a), b)
        return (x * x + y * y + z * z) ** -1.5

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Crossing the square's border reflects about the edge's midpoint: the texel beyond
        # column 0 at row j is (row N-1-j, column 0), and likewise for the other edges.
        _, H, W = shape
        jj = np.arange(-1, H + 1)[:, None] * np.ones((1, W + 2), np.int64)
        ii = np.arange(-1, W + 1)[None, :] * np.ones((H + 2, 1), np.int64)
        outx = (ii < 0) | (ii >= W)
        ii = np.where(ii < 0, -ii - 1, np.where(ii >= W, 2 * W - ii - 1, ii))
        jj = np.where(outx, H - 1 - jj, jj)
        outy = (jj < 0) | (jj >= H)
        jj = np.where(jj < 0, -jj - 1, np.where(jj >= H, 2 * H - jj - 1, jj))
        ii = np.where(outy, W - 1 - ii, ii)
        return (jj * W + ii).astype(np.int64)[None]


class ParaboloidLayout(Layout):
    """Dual paraboloid, two squares side by side: left z >= 0, right z < 0."""

    name = "paraboloid"
    masked = True
    mirrored = True  # (x -> W - x takes one disc onto the other, mirrored)

    def shape(self, size: int) -> Shape:
        return (1, size, 2 * size)

    def _aspect_text(self) -> str:
        return "two squares side by side (2N x N)"

    def _split(self, x: F64, y: F64, shape: Shape) -> tuple[F64, F64, NDArray[np.bool_]]:
        _, H, W = shape
        s = W // 2
        back = x >= s
        xl = np.where(back, x - s, x)
        return 2.0 * xl / s - 1.0, 1.0 - 2.0 * y / H, back

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b, back = self._split(np.asarray(x, float), np.asarray(y, float), shape)
        r2 = a * a + b * b
        ok = r2 <= 1.0
        scale = np.where(r2 > 1.0, 1.0 / np.sqrt(np.maximum(r2, 1e-300)), 1.0)
        a, b = a * scale, b * scale
        r2 = np.minimum(r2, 1.0)
        dz = (1.0 - r2) / (1.0 + r2)
        dx = 2.0 * a / (1.0 + r2)
        dy = 2.0 * b / (1.0 + r2)
        d = np.stack([np.where(back, -dx, dx), dy, np.where(back, -dz, dz)], axis=-1)
        return d, ok

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        s = W // 2
        d = np.asarray(dirs, dtype=np.float64)
        d = d / np.maximum(norm3(d)[..., None], 1e-300)
        back = d[..., 2] < 0
        den = 1.0 + np.abs(d[..., 2])
        a = np.where(back, -d[..., 0], d[..., 0]) / den
        b = d[..., 1] / den
        x = (a + 1.0) * 0.5 * s + np.where(back, s, 0)
        y = (1.0 - b) * 0.5 * H
        return np.zeros(x.shape, np.intp), x, y

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        a, b, _ = self._split(np.asarray(x, float), np.asarray(y, float), shape)
        r2 = a * a + b * b
        return np.where(r2 <= 1.0, 4.0 / (1.0 + r2) ** 2, 0.0) * (4.0 / ((W // 2) * H))

    def inside(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b, _ = self._split(np.asarray(x, float), np.asarray(y, float), shape)
        return a * a + b * b <= 1.0  # (as in texel_to_dir)


LAYOUTS: dict[str, Layout] = {
    lay.name: lay
    for lay in (
        LatLongLayout(),
        CubeLayout(),
        MirrorBallLayout(),
        AngularLayout(),
        SphereMapLayout(),
        ParaboloidLayout(),
        OctahedralLayout(),
    )
}
#: Layouts with their own in-memory map type.
IMAGE_LAYOUTS = tuple(LAYOUTS)
#: File arrangements of a cube map (in memory they are :class:`CubeMap`).
CUBE_FILE_LAYOUTS = ("hcross", "vcross", "hstrip", "vstrip", "faces")
ALL_LAYOUTS = IMAGE_LAYOUTS + CUBE_FILE_LAYOUTS


def get_layout(name: str) -> Layout:
    """The geometry of ``name``; the cube file arrangements share the cube's."""
    if name in CUBE_FILE_LAYOUTS:
        return LAYOUTS["cube"]
    try:
        return LAYOUTS[name]
    except KeyError:
        raise EnvshadeError(
            f"unknown layout {name!r}: use one of {', '.join(ALL_LAYOUTS)}"
        ) from None
