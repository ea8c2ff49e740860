"""Argument and memory checks of the public light functions, made before any work starts.

Measured peaks (maximum resident size less the interpreter's, 2026-12, 1024 x 512 RGB
lat-long source): ``irradiance_map`` "fast" holds a (normals x 1024) float32 matrix of the
bright texels, 4 KiB per output texel; brute force about 200 bytes per source texel plus a
few hundred per output texel; ``prefilter_specular`` 256 and 512 about 250 and 320 MiB (a
100 MiB batch of lookups, then about 150 bytes per cube texel of mip 0);
``sh_project`` the lat-long basis (rows x (order+1)^2 float64) and the rotation's two
(8 order x (order+1)^2) bases; ``brdf_lut`` its float64 table and one row's (size x samples)
temporaries. Each estimate rounds these up.
"""

from __future__ import annotations

from typing import Any

from ..checks import as_choice, as_instance, as_int, finite_map
from ..envmap import EnvMap
from ..envmap.maps import ENV_HINT
from ..errors import EnvshadeError
from ..limits import check_memory

#: Highest SH order: the projection's per-band rotation costs O(order^4) (64: about 1 s here).
MAX_SH_ORDER = 64
#: Most median-cut lights (each cut is a step of a Python loop over the regions).
MAX_LIGHTS = 4096
#: Largest BRDF table (its cost is size^2 x samples: 1024 at 512 samples takes about 30 s).
MAX_LUT = 1024
#: Most importance samples per texel or table entry.
MAX_SAMPLES = 1 << 16

_BATCH = 100 * 2**20  # the specular filter's batch of lookups


def check_env(env: Any, name: str = "env") -> EnvMap:
    """``env`` is an EnvMap with finite texels (TypeError / EnvshadeError otherwise)."""
    return finite_map(name, as_instance(name, env, EnvMap, ENV_HINT))  # type: ignore[no-any-return]


def _texels(env: EnvMap) -> tuple[int, int, int, int]:
    """(texels, channels, rows, columns) of ``env``'s data."""
    s = env.data.shape
    return int(env.data.size // s[-1]), int(s[-1]), int(s[-3]), int(s[-2])


def sh_bytes(env: EnvMap, order: int) -> float:
    """Peak bytes of ``sh_project(env, order)``."""
    t, c, h, w = _texels(env)
    n = (order + 1) ** 2
    rot = 2.0 * (8 * order + 20) * n * 8  # the two bases of sh_rotation_matrices
    if env.layout == "latlong":
        return 2.0 * h * n * 8 + rot + (2 * order + 1) * (w * 8 + h * c * 16)
    return 48.0 * t + 2.0 * min(t, max(1, (1 << 25) // n)) * n * 8 + rot


def check_sh(env: EnvMap, order: Any, name: str = "order") -> int:
    """``order`` as a whole number in 0..MAX_SH_ORDER whose projection fits the budget."""
    o = as_int(name, order, lo=0, hi=MAX_SH_ORDER)
    check_memory(
        sh_bytes(env, o),
        f"an order-{o} SH projection",
        option=name,
        estimate_of=lambda v: sh_bytes(env, v),
        lo=0,
    )
    return o


def irradiance_bytes(env: EnvMap, n_out: int, method: str) -> float:
    """Peak bytes of irradiance at ``n_out`` normals by ``method``."""
    t, c, _, _ = _texels(env)
    per_normal = {"fast": 4096 + 400, "brute": 600, "sh": 400}.get(method, 4500)
    per_src = 200 if method == "brute" else 64
    return float(n_out) * (per_normal + 32 * c) + float(t) * per_src * max(1.0, c / 3)


def check_irradiance(env: EnvMap, size: Any, method: str, layout: str, name: str = "size") -> int:
    """``size`` as a whole number >= 1 whose irradiance map fits the budget."""
    from ..envmap import get_layout

    n = as_int(name, size, lo=1)
    as_choice("method", method, ("fast", "sh", "brute"))
    geo = get_layout(layout)

    def est(s: int) -> float:
        p, h, w = geo.shape(s)
        return irradiance_bytes(env, p * h * w, method)

    check_memory(
        est(n), f"a {layout} irradiance map of size {n} ({method})", option=name, estimate_of=est
    )
    return n


def specular_bytes(size: int, mips: int, channels: int = 3) -> float:
    """Peak bytes of ``prefilter_specular`` at ``size`` (mips add a third at most)."""
    return _BATCH + 6.0 * size * size * (200 + 8 * channels)


def check_specular(
    env: EnvMap, size: Any, mips: Any, samples: Any, names: tuple[str, str] = ("size", "mips")
) -> tuple[int, int, int | None]:
    """(size, mips, samples) checked: whole numbers, a power-of-two size, within budget."""
    s = as_int(names[0], size, lo=1)
    if s & (s - 1):
        raise EnvshadeError(f"{names[0]} (specular) must be a power of two, got {s}")
    m = as_int(names[1], mips, lo=1, hi=32)  # mips past 1 x 1 repeat it
    n = None if samples is None else as_int("samples", samples, lo=1, hi=MAX_SAMPLES)
    c = int(env.data.shape[-1])
    check_memory(
        specular_bytes(s, m, c),
        f"a specular cube of size {s}",
        option=names[0],
        largest=_largest_power_of_two(lambda v: specular_bytes(v, m, c)),
    )
    return s, m, n


def _largest_power_of_two(est: Any) -> int | None:
    from ..limits import memory_budget

    budget, best, v = memory_budget(), None, 1
    while v < 1 << 30 and est(v) <= budget:
        best, v = v, 2 * v
    return best


def lut_bytes(size: int, samples: int) -> float:
    """Peak bytes of ``brdf_lut(size, samples)``: the table and one row's temporaries."""
    return 24.0 * size * size + 14 * 8.0 * size * samples


def check_lut(size: Any, samples: Any, name: str = "size") -> tuple[int, int]:
    """(size, samples) as whole numbers >= 1 whose table fits the budget."""
    s = as_int(name, size, lo=1, hi=MAX_LUT)
    n = as_int("samples", samples, lo=1, hi=MAX_SAMPLES)
    check_memory(
        lut_bytes(s, n),
        f"a {s} x {s} BRDF table",
        option=name,
        estimate_of=lambda v: lut_bytes(v, n),
    )
    return s, n
