"""Every layout's geometry, written once: direction <-> texel maps, Jacobians, solid angles.

A layout stores texels on ``P`` planes of ``H x W`` (``P = 6`` for the cube, else 1); ``shape
= (P, H, W)``. Continuous coordinates ``(x, y)`` run along a plane's columns and rows; texel
``(j, i)`` covers ``[i, i+1) x [j, j+1)``. Every layout defines ``texel_to_dir(p, x, y, shape)
-> (dirs, inside)``, its inverse ``dir_to_texel(dirs, shape) -> (p, x, y)``, ``jacobian`` (sr
per texel^2, 0 off the map), ``solid_angles(shape)`` (P, H, W) and ``pad_table(shape)``: the
flat index of the texel one step beyond each edge, (P, H + 2, W + 2), or NO_DATA, CORNER (a
cube corner: the mean of the three texels there, as GL_TEXTURE_CUBE_MAP_SEAMLESS), POLE_N /
POLE_S (a lat-long pole: the mean of the first / last row).

The maps keep the dtype of their arguments (float32 in, float32 out); cached tables are float64
unless asked. Conventions: :mod:`envshade.conventions`; the disc and octahedral layouts follow
Debevec's probe orientation (image centre +Z, image up +Y, image right +X).

``latlong``    (H, 2H), size = H. Exact solid angles (2 pi / W)(cos theta_top - cos theta_bottom).
``cube``       (6, N, N) OpenGL faces, size = N. Exact solid angles: the closed form
               atan2(x y, sqrt(x^2 + y^2 + 1)) of a face rectangle, differenced over corners.
``mirrorball`` (N, N) orthographic view of a mirror sphere: the normal at image point (a, b) is
               (a, b, sqrt(1 - a^2 - b^2)), the direction seen there reflects the view ray -Z.
               Equal-area: d omega = 4 dA (16 / N^2 per texel inside the disc).
``spheremap``  (N, N) OpenGL GL_SPHERE_MAP: the mirror ball with row j at t = (j + 0.5) / N
               counted upwards (t = 0 is the first row glTexImage2D uploads).
``angular``    (N, N) Debevec's angular map: radius r = theta / pi, theta the angle from +Z;
               d omega = pi^2 sin(theta) / theta dA.
``paraboloid`` (N, 2N) dual paraboloid (Heidrich & Seidel 1998): the left square holds z >= 0
               with (a, b) = (x, y) / (1 + z); the right square z < 0 seen after a half turn
               about +Y, (a, b) = (-x, y) / (1 - z). d omega = 4 / (1 + a^2 + b^2)^2 dA.
``octahedral`` (N, N) (Engelhardt & Dachsbacher 2008; Cigolle et al. 2014): p = d / |d|_1; the
               inner diamond holds z >= 0 with (a, b) = (p_x, p_y), the corners fold z < 0.
               d omega = dA / |p|^3 on the octahedron.

The solid angles of the disc and octahedral layouts are the Jacobian's 4 x 4 midpoint rule per
texel (16 x 16 for texels cut by a disc's rim), integrated over one quadrant and mirrored (these
layouts are symmetric under both flips of the image). A texel belongs to the disc when its centre
does; the slivers of the disc in texels whose centre lies outside go to the nearest texel
inside, so the footprints tile the sphere (sums within 1e-4 of 4 pi for N = 16 .. 256).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..conventions import CUBE_MAJOR_AXIS, CUBE_MAJOR_SIGN, CUBE_SC, CUBE_TC
from ..errors import EnvshadeError

__all__ = ["Layout", "LAYOUTS", "IMAGE_LAYOUTS", "CUBE_FILE_LAYOUTS", "ALL_LAYOUTS", "get_layout",
           "latlong_texel_directions", "latlong_solid_angles"]  # fmt: skip

Array = NDArray[np.floating]
F64 = NDArray[np.float64]
Shape = tuple[int, int, int]
#: Pad-table codes: no data there, a cube corner, the lat-long poles.
NO_DATA, CORNER, POLE_N, POLE_S = -1, -2, -3, -4
#: Sub-samples per texel edge for the midpoint rule, and for texels cut by a disc's rim.
_SUB, _RIM = 4, 16


def _length(d: Array) -> Array:
    """Lengths of vectors (..., 3) (np.linalg.norm(axis=-1) is 3x slower on (n, 3) arrays)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.sqrt(x * x + y * y + z * z)


def _stack(x: Array, y: Array, z: Array) -> Array:
    """(..., 3) from three broadcastable components, in their common dtype."""
    x, y, z = np.broadcast_arrays(x, y, z)
    out = np.empty(x.shape + (3,), np.result_type(x, y, z))
    out[..., 0], out[..., 1], out[..., 2] = x, y, z
    return out


class Layout:
    """Geometry of one layout family; stateless, methods take the plane shape (P, H, W)."""

    name = "abstract"
    planes = 1
    #: True where some texels hold no data (outside a disc).
    masked = False
    #: Solid angles symmetric under both flips of the image (integrated over one quadrant).
    mirrored = False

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
        """Raise EnvshadeError if (P, H, W) is not a valid plane shape of this layout."""
        if shape[0] != self.planes or shape[1] < 1 or shape[2] < 1:
            raise EnvshadeError(f"{self.name}: bad shape {shape}")
        if self.aspect and self.shape(self.size_of(shape)) != tuple(shape):
            raise EnvshadeError(f"{self.name} maps are {self.aspect}, got {shape[2]}x{shape[1]}")

    #: The aspect every map of the layout has ("": any H x W).
    aspect = "square (N x N)"

    # -- the maps (each layout overrides) ----------------------------------------------------
    def texel_to_dir(self, p: ArrayLike, x: Array, y: Array, shape: Shape) -> tuple[Array, NDArray]:
        raise NotImplementedError

    def dir_to_texel(self, dirs: Array, shape: Shape) -> tuple[NDArray[np.intp], Array, Array]:
        raise NotImplementedError

    def jacobian(self, p: ArrayLike, x: Array, y: Array, shape: Shape) -> Array:
        raise NotImplementedError

    def inside(self, p: ArrayLike, x: Array, y: Array, shape: Shape) -> NDArray[np.bool_]:
        """Whether points hold data (texel_to_dir's mask; disc layouts test the radius alone)."""
        return np.asarray(self.texel_to_dir(p, x, y, shape)[1], bool)

    # -- derived, cached ---------------------------------------------------------------------
    def centres(self, shape: Shape, dtype: type = np.float64
                ) -> tuple[NDArray[np.intp], Array, Array]:  # fmt: skip
        """Plane index and centre coordinates of every texel, each (P, H, W)."""
        axes = [np.arange(shape[0])] + [np.arange(n, dtype=dtype) + 0.5 for n in shape[1:]]
        p, y, x = np.meshgrid(*axes, indexing="ij")
        return p.astype(np.intp), x, y  # type: ignore[return-value]

    def texel_directions(self, shape: Shape, dtype: type = np.float64) -> Array:
        """Unit directions of every texel centre, (P, H, W, 3) (finite also where masked);
        read-only and cached."""
        return _texel_directions(self, tuple(shape), np.dtype(dtype))[0]

    def valid(self, shape: Shape) -> NDArray[np.bool_]:
        """(P, H, W) bool, read-only: the texels that hold data (all: a broadcast True)."""
        if not self.masked:
            return np.broadcast_to(np.True_, shape)
        return _texel_directions(self, tuple(shape), np.dtype(np.float64))[1]

    def solid_angles(self, shape: Shape) -> F64:
        """Solid angle (sr) of every texel, (P, H, W), 0 where masked; read-only and cached."""
        return _cached(self, tuple(shape), "solid")

    def pad_table(self, shape: Shape) -> NDArray[np.int64]:
        """(P, H + 2, W + 2) int64: entry [p, j + 1, i + 1] is the flat index of the texel that
        filtering reads at (p, j, i), j in -1..H and i in -1..W, or a code (module docstring)."""
        return _cached(self, tuple(shape), "pad")

    def nearest_valid(self, shape: Shape) -> NDArray[np.int64]:
        """(P, H + 2, W + 2): flat index of the nearest texel holding data (for fallbacks)."""
        return _cached(self, tuple(shape), "nearest")

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Default: nothing beyond the plane's edges, and no data where masked.
        P, H, W = shape
        table = np.full((P, H + 2, W + 2), NO_DATA, dtype=np.int64)
        idx = np.arange(P * H * W, dtype=np.int64).reshape(P, H, W)
        table[:, 1:-1, 1:-1] = np.where(self.valid(shape), idx, NO_DATA)
        return table

    def _nearest(self, shape: Shape) -> NDArray[np.int64]:
        from scipy.ndimage import distance_transform_edt

        table = self.pad_table(shape)
        out = np.array(table)
        for p in range(shape[0]):
            if (table[p] < 0).any():
                _, (jj, ii) = distance_transform_edt(table[p] < 0, return_indices=True)
                out[p] = table[p][jj, ii]
        return out

    def _solid(self, shape: Shape) -> F64:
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
            # The nearest texel breaks ties one way: the mean of the four mirror images keeps
            # the sum and the symmetry (no valid centre lies on the rim).
            out = 0.5 * (out + out[:, ::-1])
            out = 0.5 * (out + out[:, :, ::-1])
        return out

    def _integrate(self, shape: Shape, where: NDArray[np.bool_] | None, k: int,
                   count: bool = False) -> F64:  # fmt: skip
        """(P, H, W): the mean of the Jacobian (with ``count``: of :meth:`inside`) over k x k
        sub-samples of each texel in ``where`` (default all; 0 elsewhere). ``mirrored``
        layouts integrate the top-left quadrant and mirror it."""
        P, H, W = shape
        todo = np.ones(shape, bool) if where is None else where.copy()
        h2, w2 = (H + 1) // 2, (W + 1) // 2
        if self.mirrored:
            todo[:, h2:] = False
            todo[:, :, w2:] = False
        p, x, y = self.centres(shape)
        p, x, y = p[todo], x[todo], y[todo]
        acc = np.zeros(p.shape)
        for oy in (np.arange(k) + 0.5) / k - 0.5:
            for ox in (np.arange(k) + 0.5) / k - 0.5:
                f = self.inside if count else self.jacobian
                acc += f(p, x + ox, y + oy, shape)
        out = np.zeros(shape)
        out[todo] = acc / (k * k)
        if self.mirrored:  # x -> W - x and y -> H - y (odd sizes share the middle line)
            out[:, :h2, W - w2 :] = out[:, :h2, :w2][:, :, ::-1]
            out[:, H - h2 :] = out[:, :h2][:, ::-1]
        return out


@functools.lru_cache(maxsize=32)
def _texel_directions(layout: Layout, shape: Shape, dtype: np.dtype) -> tuple[Array, NDArray]:
    p, x, y = layout.centres(shape, dtype.type)
    d, ok = layout.texel_to_dir(p, x, y, shape)
    for table in (d, ok := np.asarray(ok, bool)):
        table.setflags(write=False)
    return d, ok


@functools.lru_cache(maxsize=64)
def _cached(layout: Layout, shape: Shape, what: str) -> NDArray:
    table = {"solid": layout._solid, "pad": layout._pad, "nearest": layout._nearest}[what](shape)
    table.setflags(write=False)
    return table


# -- lat-long -------------------------------------------------------------------------------
class LatLongLayout(Layout):
    """Equirectangular: row 0 is +Y, u = 0.5 looks at -Z, u = 0.75 at +X."""

    name = "latlong"
    aspect = ""  # (any H x W is a valid lat-long grid: 2:1 is only the usual aspect)

    def shape(self, size: int) -> Shape:
        return (1, size, 2 * size)

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        phi, theta = x * (2.0 * math.pi / W), y * (math.pi / H)
        st = np.sin(theta)
        d = _stack(-np.sin(phi) * st, np.cos(theta), np.cos(phi) * st)
        return d, np.ones(d.shape[:-1], bool)

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        d = np.asarray(dirs)
        x, y, z = d[..., 0], d[..., 1], d[..., 2]
        u = np.arctan2(-x, z) * (1.0 / (2.0 * math.pi))
        u = np.where(u < 0, u + 1.0, u)
        v = 0.5 - np.arctan2(y, np.sqrt(x * x + z * z)) * (1.0 / math.pi)
        return np.zeros(u.shape, np.intp), u * W, v * H

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        return (2.0 * np.pi / W) * (np.pi / H) * np.abs(np.sin(np.pi * y / H))

    def _solid(self, shape: Shape) -> F64:  # (one row's angles, broadcast: not H x W floats)
        _, H, W = shape
        ct = np.cos(np.pi * np.arange(H + 1) / H)
        return np.broadcast_to(((2.0 * np.pi / W) * (ct[:-1] - ct[1:]))[None, :, None], shape)

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Wrap in u; beyond the first (last) row lies the pole, the mean of that row, which the
        # sampler reaches linearly over the half texel between the row's centres and the pole.
        _, H, W = shape
        jj = np.arange(-1, H + 1)[:, None]
        ii = np.arange(-1, W + 1)[None, :] % W
        table = (np.clip(jj, 0, H - 1) * W + ii).astype(np.int64)
        table[0, :], table[-1, :] = POLE_N, POLE_S
        return table[None]


def latlong_texel_directions(height: int, width: int | None = None) -> F64:
    """Unit directions of the texel centres of a lat-long map: (H, W, 3)."""
    shape = LAYOUTS["latlong"].shape(height) if width is None else (1, height, width)
    return np.array(LAYOUTS["latlong"].texel_directions(shape)[0])


def latlong_solid_angles(height: int, width: int | None = None) -> F64:
    """Exact solid angle of every texel, (H, W): (2 pi / W) (cos theta_top - cos theta_bottom)."""
    width = 2 * height if width is None else width
    return np.array(LAYOUTS["latlong"].solid_angles((1, height, width))[0])


# -- cube -----------------------------------------------------------------------------------
#: (6, 3, 3): for face f the world vectors of sc, of tc and of the face centre (OpenGL table).
_CUBE_BASIS = np.zeros((6, 3, 3))
for _f in range(6):
    _CUBE_BASIS[_f, 0, CUBE_SC[_f, 0]] = CUBE_SC[_f, 1]
    _CUBE_BASIS[_f, 1, CUBE_TC[_f, 0]] = CUBE_TC[_f, 1]
    _CUBE_BASIS[_f, 2, CUBE_MAJOR_AXIS[_f]] = CUBE_MAJOR_SIGN[_f]


class CubeLayout(Layout):
    """OpenGL cube map (6, N, N): faces +X, -X, +Y, -Y, +Z, -Z, row j at t = (j + 0.5) / N."""

    name = "cube"
    planes = 6

    def shape(self, size: int) -> Shape:
        return (6, size, size)

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        # d = sc A[f] + tc B[f] + C[f], normalised (the OpenGL table inverted).
        n = shape[1]
        x = np.asarray(x)
        sc, tc = x * (2.0 / n) - 1.0, np.asarray(y) * (2.0 / n) - 1.0
        basis = _CUBE_BASIS.astype(np.result_type(sc, tc), copy=False)[np.asarray(p, np.intp)]
        inv = 1.0 / np.sqrt(1.0 + sc * sc + tc * tc)
        d = (sc[..., None] * basis[..., 0, :] + tc[..., None] * basis[..., 1, :]) + basis[..., 2, :]
        d *= inv[..., None]
        return d, np.ones(d.shape[:-1], bool)

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        # The major-axis rule; ties go to X before Y before Z, a zero major axis counts as +.
        n = shape[1]
        d = np.asarray(dirs)
        x, y, z = d[..., 0], d[..., 1], d[..., 2]
        ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
        isx = (ax >= ay) & (ax >= az)
        isy = ~isx & (ay >= az)
        major = np.where(isx, x, np.where(isy, y, z))
        sign = np.where(major < 0, -1.0, 1.0).astype(d.dtype)
        sc = np.where(isx, -sign * z, np.where(isy, x, sign * x))
        tc = np.where(isy, sign * z, -y)
        inv = 1.0 / np.where(major != 0, np.abs(major), 1.0)
        face = (2 * np.where(isx, 0, np.where(isy, 1, 2)) + (major < 0)).astype(np.intp)
        return face, (sc * inv + 1.0) * (0.5 * n), (tc * inv + 1.0) * (0.5 * n)

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        n = shape[1]
        sc, tc = 2.0 * x / n - 1.0, 2.0 * y / n - 1.0
        return (4.0 / (n * n)) / (1.0 + sc * sc + tc * tc) ** 1.5

    def _solid(self, shape: Shape) -> F64:
        n = shape[1]  # corners at e = k / n, k = 2 i - n; the area is odd in x and in y
        k, c = 2 * np.arange(n + 1) - n, np.arange(n % 2, n + 1, 2) / n
        quadrant = np.arctan2(c[:, None] * c, np.sqrt(c[:, None] ** 2 + c * c + 1.0))  # (at |e|)
        area = quadrant[abs(k) // 2][:, abs(k) // 2]  # (then in place: fresh pages are slow)
        area *= np.sign(k)[:, None]
        area *= np.sign(k)
        w = area[1:, 1:] - area[:-1, 1:]
        w -= area[1:, :-1]
        w += area[:-1, :-1]
        return np.broadcast_to(np.ascontiguousarray(w.T), shape)  # (one face, shared)

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Beyond an edge: the texel of the adjacent face found by stepping a hair across it;
        # corners (where only three texels exist) are CORNER.
        n = shape[1]
        table = np.full((6, n + 2, n + 2), CORNER, np.int64)
        table[:, 1:-1, 1:-1] = np.arange(6 * n * n).reshape(6, n, n)
        k = np.arange(n)
        eps = 1e-7
        sides = ((0, k + 1, k + 0.5, -eps), (n + 1, k + 1, k + 0.5, n + eps),
                 (k + 1, 0, -eps, k + 0.5), (k + 1, n + 1, n + eps, k + 0.5))  # fmt: skip
        for jj, ii, x, y in sides:
            f = np.repeat(np.arange(6), n)
            xs, ys = np.tile(np.broadcast_to(x, n), 6), np.tile(np.broadcast_to(y, n), 6)
            f2, x2, y2 = self.dir_to_texel(self.texel_to_dir(f, xs, ys, shape)[0], shape)
            i2, j2 = np.clip(x2.astype(np.int64), 0, n - 1), np.clip(y2.astype(np.int64), 0, n - 1)
            table[:, jj, ii] = ((f2 * n + j2) * n + i2).reshape(6, n)
        return table


# -- square probe layouts: image point (a, b) in [-1, 1]^2, a right, b up --------------------
class _Square(Layout):
    flip_rows = False  # True: row 0 is b = -1 (GL t up)

    def _ab(self, x: Array, y: Array, shape: Shape) -> tuple[Array, Array]:
        _, H, W = shape
        a, b = 2.0 * np.asarray(x) / W - 1.0, 2.0 * np.asarray(y) / H - 1.0
        return a, (b if self.flip_rows else -b)

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        return self.ab_to_dir(*self._ab(x, y, shape))

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        d = np.asarray(dirs)
        a, b = self.dir_to_ab(d / np.maximum(_length(d)[..., None], 1e-30))
        b = b if self.flip_rows else -b
        return np.zeros(a.shape, np.intp), (a + 1.0) * (0.5 * W), (b + 1.0) * (0.5 * H)

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        return self.ab_jacobian(*self._ab(x, y, shape)) * (4.0 / (shape[1] * shape[2]))

    def inside(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b = self._ab(x, y, shape)
        return a * a + b * b <= 1.0 if self.masked else np.ones(a.shape, bool)

    # The maps on the image square, (a, b) <-> (dirs, inside), and the Jacobian there.
    def ab_to_dir(self, a: Array, b: Array) -> tuple[Array, NDArray[np.bool_]]:
        raise NotImplementedError

    def dir_to_ab(self, d: Array) -> tuple[Array, Array]:
        raise NotImplementedError

    def ab_jacobian(self, a: Array, b: Array) -> Array:
        raise NotImplementedError


def _onto_disc(a: Array, b: Array) -> tuple[Array, Array, Array]:
    """(a, b) scaled onto the unit disc where outside it, and r^2 (clamped to 1)."""
    r2 = a * a + b * b
    scale = np.where(r2 > 1.0, 1.0 / np.sqrt(np.maximum(r2, 1e-30)), 1.0)
    return a * scale, b * scale, np.minimum(r2, 1.0)


class MirrorBallLayout(_Square):
    """Orthographic view of a mirror sphere (Debevec): centre +Z, rim -Z."""

    name = "mirrorball"
    masked = mirrored = True

    def ab_to_dir(self, a, b):  # type: ignore[no-untyped-def]
        ok = a * a + b * b <= 1.0
        a, b, r2 = _onto_disc(a, b)
        nz = np.sqrt(1.0 - r2)
        return _stack(2.0 * nz * a, 2.0 * nz * b, 2.0 * nz * nz - 1.0), ok

    def dir_to_ab(self, d):  # type: ignore[no-untyped-def]
        h = d.copy()
        h[..., 2] += 1.0
        n = _length(h)
        back = n < 1e-12  # exactly -Z: the whole rim; pick its top point
        n = np.where(back, 1.0, n)
        return np.where(back, 0.0, h[..., 0] / n), np.where(back, 1.0, h[..., 1] / n)

    def ab_jacobian(self, a, b):  # type: ignore[no-untyped-def]
        return np.where(a * a + b * b <= 1.0, 4.0, 0.0)


class SphereMapLayout(MirrorBallLayout):
    """OpenGL GL_SPHERE_MAP: the mirror ball with rows counted upwards (t = 0 first)."""

    name = "spheremap"
    flip_rows = True


class AngularLayout(_Square):
    """Debevec's angular map: r = theta / pi."""

    name = "angular"
    masked = mirrored = True

    def ab_to_dir(self, a, b):  # type: ignore[no-untyped-def]
        r = np.sqrt(a * a + b * b)
        theta = np.pi * np.minimum(r, 1.0)
        k = np.where(r > 1e-12, np.sin(theta) / np.maximum(r, 1e-30), np.pi)
        return _stack(k * a, k * b, np.cos(theta)), r <= 1.0

    def dir_to_ab(self, d):  # type: ignore[no-untyped-def]
        x, y = d[..., 0], d[..., 1]
        rho = np.sqrt(x * x + y * y)
        k = np.arctan2(rho, d[..., 2]) / np.pi / np.maximum(rho, 1e-30)
        back = (rho <= 1e-30) & (d[..., 2] < 0)
        return np.where(back, 0.0, k * x), np.where(back, 1.0, k * y)

    def ab_jacobian(self, a, b):  # type: ignore[no-untyped-def]
        r = np.sqrt(a * a + b * b)
        j = np.where(r > 1e-12, np.pi * np.sin(np.pi * r) / np.maximum(r, 1e-30), np.pi**2)
        return np.where(r <= 1.0, np.maximum(j, 0.0), 0.0)


class OctahedralLayout(_Square):
    """Octahedral map: centre +Z, corners -Z, right +X, up +Y."""

    name = "octahedral"
    mirrored = True

    @staticmethod
    def _fold(a: Array, b: Array, lower: NDArray[np.bool_]) -> tuple[Array, Array]:
        """(a, b) where not ``lower``, else reflected into the other triangle of its quadrant:
        (1 - |b|, 1 - |a|) with the signs of (a, b). Image point <-> octahedron point (x, y)
        both ways (the fold is its own inverse)."""
        x = np.where(lower, (1.0 - np.abs(b)) * np.where(a >= 0, 1.0, -1.0), a)
        y = np.where(lower, (1.0 - np.abs(a)) * np.where(b >= 0, 1.0, -1.0), b)
        return x, y

    def _unfold(self, a: Array, b: Array) -> tuple[Array, Array, Array]:
        """The point of the octahedron |x| + |y| + |z| = 1 over image point (a, b)."""
        z = 1.0 - np.abs(a) - np.abs(b)
        return (*self._fold(a, b, z < 0), z)

    def ab_to_dir(self, a, b):  # type: ignore[no-untyped-def]
        p = _stack(*self._unfold(a, b))
        return p / _length(p)[..., None], np.ones(p.shape[:-1], bool)

    def dir_to_ab(self, d):  # type: ignore[no-untyped-def]
        p = d / (np.abs(d[..., 0]) + np.abs(d[..., 1]) + np.abs(d[..., 2]))[..., None]
        return self._fold(p[..., 0], p[..., 1], p[..., 2] < 0)

    def ab_jacobian(self, a, b):  # type: ignore[no-untyped-def]
        # The unfolding is area-preserving and d omega = dA_xy / |p|^3 on the octahedron.
        x, y, z = self._unfold(a, b)
        return (x * x + y * y + z * z) ** -1.5

    def _pad(self, shape: Shape) -> NDArray[np.int64]:
        # Crossing the border reflects about the edge's midpoint: beyond column 0 at row j lies
        # (row N-1-j, column 0), and likewise for the other edges.
        _, H, W = shape
        jj, ii = np.meshgrid(np.arange(-1, H + 1), np.arange(-1, W + 1), indexing="ij")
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
    masked = mirrored = True  # (x -> W - x takes one disc onto the other, mirrored)
    aspect = "two squares side by side (2N x N)"

    def shape(self, size: int) -> Shape:
        return (1, size, 2 * size)

    def _split(self, x: Array, y: Array, shape: Shape) -> tuple[Array, Array, NDArray]:
        _, H, W = shape
        s = W // 2
        back = np.asarray(x) >= s
        x = np.where(back, x - s, x)
        return 2.0 * x / s - 1.0, 1.0 - 2.0 * np.asarray(y) / H, back

    def texel_to_dir(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b, back = self._split(x, y, shape)
        ok = a * a + b * b <= 1.0
        a, b, r2 = _onto_disc(a, b)
        dx, dy, dz = 2.0 * a / (1.0 + r2), 2.0 * b / (1.0 + r2), (1.0 - r2) / (1.0 + r2)
        return _stack(np.where(back, -dx, dx), dy, np.where(back, -dz, dz)), ok

    def dir_to_texel(self, dirs, shape):  # type: ignore[no-untyped-def]
        _, H, W = shape
        s = W // 2
        d = np.asarray(dirs)
        d = d / np.maximum(_length(d)[..., None], 1e-30)
        back = d[..., 2] < 0
        den = 1.0 + np.abs(d[..., 2])
        a = np.where(back, -d[..., 0], d[..., 0]) / den
        b = d[..., 1] / den
        x = (a + 1.0) * (0.5 * s) + np.where(back, s, 0)
        return np.zeros(x.shape, np.intp), x, (1.0 - b) * (0.5 * H)

    def jacobian(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b, _ = self._split(x, y, shape)
        r2, texel = a * a + b * b, 4.0 / ((shape[2] // 2) * shape[1])
        return np.where(r2 <= 1.0, 4.0 / (1.0 + r2) ** 2, 0.0) * texel

    def inside(self, p, x, y, shape):  # type: ignore[no-untyped-def]
        a, b, _ = self._split(x, y, shape)
        return a * a + b * b <= 1.0


_ALL = (LatLongLayout(), CubeLayout(), MirrorBallLayout(), AngularLayout(), SphereMapLayout(),
        ParaboloidLayout(), OctahedralLayout())  # fmt: skip
LAYOUTS: dict[str, Layout] = {lay.name: lay for lay in _ALL}
#: Layouts with their own in-memory map type.
IMAGE_LAYOUTS = tuple(LAYOUTS)
#: File arrangements of a cube map (in memory they are a CubeMap).
CUBE_FILE_LAYOUTS = ("hcross", "vcross", "hstrip", "vstrip", "faces")
ALL_LAYOUTS = IMAGE_LAYOUTS + CUBE_FILE_LAYOUTS


def get_layout(name: str) -> Layout:
    """The geometry of ``name``; the cube file arrangements share the cube's."""
    if name in CUBE_FILE_LAYOUTS:
        return LAYOUTS["cube"]
    if name not in LAYOUTS:
        raise EnvshadeError(f"unknown layout {name!r}: use one of {', '.join(ALL_LAYOUTS)}")
    return LAYOUTS[name]
