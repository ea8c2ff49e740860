"""Conversion between any two layouts, and rotation: mip-mapped, anti-aliased, power-kept.

:func:`convert` reads every output texel from the source's mip (lat-long: rip) chain through a
cached resampling plan (:mod:`envshade.envmap.plan`: the method, the sub-sampling of small
outputs, the symmetric reduction). With ``antialias`` each channel is finally scaled so that
the output's solid-angle-weighted mean radiance equals the source's: total power sum(omega L)
then matches to the difference of the two layouts' solid-angle sums (under 1e-4), and constant
maps stay exact (the white furnace), since every output texel is a convex combination of source
texels. The scale is skipped beyond 10 % (the taps' own power error: bench/README.md).
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from ..checks import as_instance, finite_map
from .maps import ENV_HINT, EnvMap, default_size
from .plan import PLANS, PlanCache, rotation_matrix

__all__ = ["convert", "rotate", "rotation_matrix", "default_size", "clear_plan_cache"]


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
