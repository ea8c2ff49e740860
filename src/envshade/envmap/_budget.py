"""Memory estimates of the public envmap functions, checked before any work starts.

Measured peaks (``/usr/bin/time`` maximum resident size less the interpreter's, 2026-12,
from a 1024 x 512 RGB lat-long): cube and lat-long outputs take 17-21 bytes per output texel
on the symmetric plans and 28-39 on the general resampler (rotations, probe sources); the
probe, octahedral and paraboloid outputs 119-152. The estimates below round these up, plus
the source's mip levels and padded copies (about 4 copies of the source's float32 texels).
"""

from __future__ import annotations

from ..checks import as_int
from ..limits import check_memory
from .layouts import get_layout

#: Bytes per output texel for RGB, by target layout (others: _OTHER_BYTES).
_TEXEL_BYTES = {"cube": 48, "latlong": 48}
_OTHER_BYTES = 160


def convert_bytes(src_texels: int, channels: int, layout: str, size: int) -> float:
    """Peak bytes of :func:`~envshade.envmap.convert` into ``layout`` at ``size``."""
    p, h, w = get_layout(layout).shape(size)
    per = _TEXEL_BYTES.get(layout, _OTHER_BYTES) * max(1.0, channels / 3)
    return float(p * h * w) * per + 16.0 * src_texels * channels


def check_convert(env: object, layout: str, size: object) -> int:
    """``size`` as a whole number >= 1 whose conversion fits the memory budget."""
    n = as_int("size", size, lo=1)
    data = env.data  # type: ignore[attr-defined]
    c = int(data.shape[-1])
    src = int(data.size // c)
    check_memory(
        convert_bytes(src, c, layout, n),
        f"converting to a {layout} map of size {n}",
        option="size",
        estimate_of=lambda s: convert_bytes(src, c, layout, s),
    )
    return n


#: How to get an environment map, for the TypeError of a public function given something else.
ENV_HINT = (
    "wrap an array with envshade.envmap.LatLongMap(array) (or CubeMap, MirrorBallMap, ...) "
    "or load a file with envshade.load_env(path)"
)
