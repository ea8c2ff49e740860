"""Memory estimates of the public envmap functions, checked before any work starts."""

from __future__ import annotations

from ..checks import as_int
from ..limits import check_memory
from .layouts import get_layout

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
