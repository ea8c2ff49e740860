"""Environment-map containers, and conversion between any two layouts.

Every map type holds linear radiance ``data`` (float32, read-only) in its layout's array shape
and knows its geometry (:mod:`envshade.envmap.layouts`): texel directions, solid angles, the
one seamless sampler and resampler (:mod:`envshade.envmap.plan`: mip-mapped, anti-aliased,
power-kept), the one mip chain (:mod:`envshade.envmap.mips`), statistics (power, brightest
direction). :func:`convert` and :func:`rotate` are the public entry points of resampling.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_instance, as_int, finite_map
from ..conventions import luminance
from ..errors import EnvshadeError
from ..limits import check_memory
from .cubelayouts import CUBE_ARRANGEMENTS, pack_cube, unpack_cube
from .layouts import LAYOUTS, Layout, Shape, get_layout
from .mips import mip_chain
from .plan import PLANS, PlanCache, direction_plan, resample, rotation_key

__all__ = ["EnvMap", "LatLongMap", "CubeMap", "MirrorBallMap", "AngularMap", "SphereMap",
           "ParaboloidMap", "OctahedralMap", "MAP_TYPES", "make_env", "default_size",
           "convert", "rotate", "clear_plan_cache"]  # fmt: skip

E = TypeVar("E", bound="EnvMap")

#: How to get an environment map, for the TypeError of a public function given something else.
ENV_HINT = (
    "wrap an array with envshade.envmap.LatLongMap(array) (or CubeMap, MirrorBallMap, ...) "
    "or load a file with envshade.load_env(path)"
)


def check_convert(env: object, layout: str, size: object) -> int:
    """``size`` as a whole number >= 1 whose conversion into ``layout`` fits the memory budget:
    48 bytes per RGB output texel of a cube or lat-long map, 160 for the other layouts (measured
    peaks, bench/README.md), plus 16 per source texel and channel (its mips, padded copies)."""
    n = as_int("size", size, lo=1)
    c = int(env.data.shape[-1])  # type: ignore[attr-defined]
    src = int(env.data.size // c)  # type: ignore[attr-defined]
    per = (48 if layout in ("cube", "latlong") else 160) * max(1.0, c / 3)

    def need(s: int) -> float:
        p, h, w = get_layout(layout).shape(s)
        return float(p * h * w) * per + 16.0 * src * c

    check_memory(need(n), f"converting to a {layout} map of size {n}", option="size",
                 estimate_of=need)  # fmt: skip
    return n


@dataclass(frozen=True, eq=False)
class EnvMap:
    """Base class: ``data`` is linear RGB radiance, float32, in the layout's array shape."""

    data: NDArray[np.float32] = field(repr=False)
    layout: ClassVar[str] = "abstract"

    def __post_init__(self) -> None:
        kind = np.asarray(self.data).dtype.kind if not isinstance(self.data, str) else "U"
        if kind not in "biuf":
            got = "complex" if kind == "c" else f"of {np.asarray(self.data).dtype}"
            raise TypeError(f"{self.layout} map data must be an array of real numbers, not {got}")
        arr = np.ascontiguousarray(self.data, dtype=np.float32)
        arr.setflags(write=False)
        object.__setattr__(self, "data", arr)
        geo = LAYOUTS.get(self.layout)
        if geo is not None:
            if arr.ndim != (4 if geo.planes > 1 else 3):
                form = "(6, N, N, C)" if geo.planes > 1 else "(H, W, C)"
                raise EnvshadeError(f"a {self.layout} map is {form}, got {arr.shape}")
            geo.check_shape(self.plane_shape)

    # -- geometry ----------------------------------------------------------------------------
    @property
    def geometry(self) -> Layout:
        """The layout's geometry object."""
        return LAYOUTS[self.layout]

    @property
    def plane_shape(self) -> Shape:
        """(P, H, W): planes and their texel rows and columns."""
        s = self.data.shape
        return (1, s[0], s[1]) if self.data.ndim == 3 else (s[0], s[1], s[2])

    @property
    def size(self) -> int:
        """The ``size`` argument of :func:`~envshade.envmap.convert` that gives this map."""
        return self.geometry.size_of(self.plane_shape)

    @property
    def width(self) -> int:
        return int(self.data.shape[-2])

    @property
    def height(self) -> int:
        return int(self.data.shape[-3])

    @property
    def channels(self) -> int:
        return int(self.data.shape[-1])

    def directions(self) -> NDArray[np.float64]:
        """Unit direction of every texel centre, shape ``data.shape[:-1] + (3,)``."""
        d = self.geometry.texel_directions(self.plane_shape)
        return np.asarray(d, np.float64).reshape(self.data.shape[:-1] + (3,))

    def solid_angles(self) -> NDArray[np.float64]:
        """Solid angle (sr) of every texel, shape ``data.shape[:-1]`` (0 where masked)."""
        return self.geometry.solid_angles(self.plane_shape).reshape(self.data.shape[:-1])

    def valid(self) -> NDArray[np.bool_]:
        """Texels that hold data, shape ``data.shape[:-1]`` (False outside a probe's disc)."""
        return self.geometry.valid(self.plane_shape).reshape(self.data.shape[:-1])

    def sample(self, dirs: ArrayLike, filter: str = "bilinear") -> NDArray[np.float32]:
        """Radiance in directions (..., 3) -> (..., C): seamless bilinear filtering of level 0
        (across cube edges and corners, lat-long seams and poles; probes without their
        surround), or the texel holding each direction (``nearest``)."""
        if filter not in ("bilinear", "nearest"):
            raise EnvshadeError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
        d = np.asarray(dirs, dtype=np.float64)
        plan = direction_plan(self.geometry, self.plane_shape, d.reshape(-1, 3), filter)
        return plan.apply(self.data).reshape(d.shape[:-1] + (self.channels,))

    def brightest_direction(self) -> NDArray[np.float64]:
        """Unit direction of the brightest spot: the luminance-weighted centre of the texels
        within 5 degrees of the brightest texel that are at least half as bright (a sun's
        disc, not one hot texel), (3,) float64."""
        w = self.solid_angles().reshape(-1)
        ok = w > 0
        rgb = self.data.reshape(-1, self.channels)[ok]
        lum = np.asarray(luminance(rgb), np.float64)
        dirs = self.directions().reshape(-1, 3)[ok]
        k = int(np.argmax(lum))
        near = (dirs @ dirs[k] > math.cos(math.radians(5.0))) & (lum >= 0.5 * lum[k])
        c = (dirs[near] * (lum[near] * w[ok][near])[:, None]).sum(axis=0)
        n = float(np.linalg.norm(c))
        return c / n if n > 0 else np.array(dirs[k], np.float64)

    def power(self) -> NDArray[np.float64]:
        """Total power sum(omega L), the integral of L over the sphere, (C,) float64 (exact)."""
        w = self.solid_angles()[..., None]
        return (w * self.data).reshape(-1, self.channels).sum(axis=0)

    # -- derived maps --------------------------------------------------------------------------
    def with_data(self: E, data: ArrayLike) -> E:
        """A map of the same type holding ``data``."""
        return type(self)(np.asarray(data, dtype=np.float32))

    def mips(self: E, min_size: int = 1) -> list[E]:
        """Mip chain (level 0 first) by 2 x 2 solid-angle-weighted box filtering; power-exact
        (see :func:`envshade.envmap.mip_chain`)."""
        ps = self.plane_shape
        levels = mip_chain(self.geometry, ps, self.data.reshape(ps + (self.channels,)), min_size)
        planar = self.data.ndim == 3
        return [self] + [self.with_data(lev[0] if planar else lev) for lev in levels[1:]]

    def convert(self, layout: str, size: int | None = None, *, rotation: ArrayLike | None = None,
                filter: str = "bilinear", antialias: bool = True, plans: PlanCache | None = None
                ) -> EnvMap:  # fmt: skip
        """This map in another layout; see :func:`envshade.envmap.convert`."""
        name = "cube" if layout in CUBE_ARRANGEMENTS or layout == "faces" else layout
        dst = get_layout(layout)  # refuses an unknown name (cube arrangements: the cube's)
        if filter not in ("bilinear", "nearest"):
            raise EnvshadeError(f"unknown filter {filter!r}: use 'nearest' or 'bilinear'")
        size = check_convert(self, name, default_size(self, name) if size is None else size)
        dst_shape = dst.shape(size)
        rot = rotation_key(rotation)
        if name == self.layout and dst_shape == self.plane_shape and rot is None:
            return self
        out = resample(
            self.geometry, self.plane_shape, self.data, dst, dst_shape, rotation=rot,
            filter=filter, antialias=bool(antialias) and filter == "bilinear", plans=plans,
        )  # fmt: skip
        return MAP_TYPES[name](out.reshape(dst.array_shape(dst_shape) + (self.channels,)))

    def rotated(self: E, rotation: ArrayLike) -> E:
        """The environment turned by a 3x3 rotation: radiance from d moves to R d."""
        return cast(E, self.convert(self.layout, self.size, rotation=rotation))

    def to_latlong(self, height: int | None = None) -> LatLongMap:
        """Resample to a lat-long map of ``height`` rows (default: about this map's detail)."""
        return cast(LatLongMap, self.convert("latlong", height))

    def to_cube(self, size: int, antialias: bool = True) -> CubeMap:
        """Resample to an OpenGL cube of ``size``^2 faces (anti-aliased, power-kept; without
        ``antialias`` plain seamless bilinear)."""
        return cast(CubeMap, self.convert("cube", size, antialias=antialias))

    # -- display -------------------------------------------------------------------------------
    def _repr_png_(self) -> bytes:
        from .._imaging import png_bytes, tonemap

        return png_bytes(tonemap(self.preview()))

    def preview(self) -> NDArray[np.float32]:
        """A displayable float image of the map (its own array for 2-D layouts)."""
        return self.data

    def __repr__(self) -> str:
        return f"{type(self).__name__}({'x'.join(map(str, self.data.shape))})"


@dataclass(frozen=True, eq=False, repr=False)
class LatLongMap(EnvMap):
    """Equirectangular map, data (H, W, C); see :mod:`envshade.conventions`."""

    layout: ClassVar[str] = "latlong"


@dataclass(frozen=True, eq=False, repr=False)
class CubeMap(EnvMap):
    """OpenGL cube map, data (6, N, N, C): [face, row (t), column (s)]."""

    layout: ClassVar[str] = "cube"

    def __post_init__(self) -> None:
        arr = np.asarray(self.data)
        if arr.ndim != 4 or arr.shape[0] != 6 or arr.shape[1] != arr.shape[2]:
            raise EnvshadeError(f"a cube map is (6, N, N, C), got {arr.shape}")
        super().__post_init__()

    def preview(self) -> NDArray[np.float32]:
        """Horizontal cross (4:3) view of the faces, black where there is no face."""
        return pack_cube(self.data, "hcross")


@dataclass(frozen=True, eq=False, repr=False)
class MirrorBallMap(EnvMap):
    """Mirror-ball probe (N, N, C), Debevec's orientation; zero outside the disc."""

    layout: ClassVar[str] = "mirrorball"


@dataclass(frozen=True, eq=False, repr=False)
class AngularMap(EnvMap):
    """Debevec angular map (N, N, C); zero outside the disc."""

    layout: ClassVar[str] = "angular"


@dataclass(frozen=True, eq=False, repr=False)
class SphereMap(EnvMap):
    """OpenGL GL_SPHERE_MAP (N, N, C), row 0 at t = 0 (bottom); zero outside the disc."""

    layout: ClassVar[str] = "spheremap"


@dataclass(frozen=True, eq=False, repr=False)
class ParaboloidMap(EnvMap):
    """Dual paraboloid (N, 2N, C): front (z >= 0) left, back right; zero outside the discs."""

    layout: ClassVar[str] = "paraboloid"


@dataclass(frozen=True, eq=False, repr=False)
class OctahedralMap(EnvMap):
    """Octahedral map (N, N, C): centre +Z, corners -Z."""

    layout: ClassVar[str] = "octahedral"


_TYPES = (LatLongMap, CubeMap, MirrorBallMap, AngularMap, SphereMap, ParaboloidMap, OctahedralMap)
MAP_TYPES: dict[str, type[EnvMap]] = {t.layout: t for t in _TYPES}


def make_env(layout: str, data: ArrayLike) -> EnvMap:
    """A map of type ``layout`` (cube arrangements give a CubeMap of ``data``'s faces)."""
    if layout in CUBE_ARRANGEMENTS:
        return CubeMap(unpack_cube(data, layout))
    if layout == "faces":
        return CubeMap(np.asarray(data))
    get_layout(layout)  # refuses an unknown name
    return MAP_TYPES[layout](np.asarray(data))


def default_size(env: EnvMap, layout: str) -> int:
    """A target ``size`` with about the same angular resolution as ``env``: as many texels
    (6 N^2 for a cube, 2 H^2 for lat-long and paraboloid, N^2 for the square layouts; the
    disc layouts get the edge whose disc holds as many)."""
    n, geo = float(np.count_nonzero(env.solid_angles())), get_layout(layout)
    per = {"cube": 6.0, "latlong": 2.0, "paraboloid": 2.0}.get(geo.name)  # (texels per size^2)
    per = per or (math.pi / 4.0 if geo.masked else 1.0)  # (a disc holds pi / 4 of its square)
    return max(1, int(round(math.sqrt(n / per))))


def convert(env: EnvMap, layout: str, size: int | None = None, *, rotation: ArrayLike | None = None,
            filter: str = "bilinear", antialias: bool = True, plans: PlanCache | None = None
            ) -> EnvMap:  # fmt: skip
    """Resample ``env`` into ``layout`` (any name in ALL_LAYOUTS) at ``size``.

    size : face edge for cube layouts, height for lat-long and paraboloid, edge for the square
        layouts; default :func:`default_size`. Cube file arrangements (hcross, vcross, hstrip,
        vstrip, faces) give a :class:`CubeMap`; :func:`envshade.io.save_env` arranges it.
    rotation : 3x3 rotation matrix or (yaw, pitch, roll) radians: radiance from d moves to R d.
    filter : ``bilinear`` (anti-aliased, power-preserving trilinear mip-mapping when
        ``antialias``; plain seamless bilinear otherwise) or ``nearest``.
    plans : the :class:`~envshade.envmap.plan.PlanCache` to take the plan from (default the
        package's :data:`~envshade.envmap.plan.PLANS`).
    Returns a new map; converting to the same layout and size with no rotation returns ``env``.
    """
    finite_map("env", as_instance("env", env, EnvMap, ENV_HINT))
    return env.convert(
        layout, size, rotation=rotation, filter=filter, antialias=antialias, plans=plans
    )


def rotate(env: EnvMap, rotation: ArrayLike) -> EnvMap:
    """``env`` turned by a 3x3 rotation or (yaw, pitch, roll) radians, same layout and size."""
    return convert(env, env.layout, env.size, rotation=rotation)


def clear_plan_cache() -> None:
    """Forget every plan of the package's default cache."""
    PLANS.clear()
