"""Frame limits: the size, MSAA level and memory of one rendered frame, checked before GL work."""

from __future__ import annotations

from typing import Any

from ..errors import EnvshadeError

__all__ = ["MAX_EDGE", "MSAA_LEVELS", "render_bytes", "check_frame"]

#: Largest image edge (OpenGL implementations allow 16384 at least on current hardware).
MAX_EDGE = 16384
#: MSAA sample counts OpenGL accepts (0 and 1: off); more than the driver's maximum is clamped.
MSAA_LEVELS = (0, 1, 2, 4, 8, 16, 32, 64)


def render_bytes(width: int, height: int, msaa: int) -> float:
    """Peak bytes of a frame: measured 91 and 166 bytes per pixel at 2048 x 2048 with MSAA
    off and 4 (framebuffers, read-back, tone mapping), rounded up to 100 + 32 per sample."""
    return float(width) * height * (100 + 32 * max(1, msaa))


def check_frame(size: Any, msaa: Any) -> tuple[int, int, int]:
    """(width, height, msaa) checked: whole numbers, edges in 1..MAX_EDGE, msaa one of
    MSAA_LEVELS, and the frame within the memory budget (refused before any GL work)."""
    from ..checks import as_int
    from ..limits import check_memory, largest_fitting, memory_budget

    if isinstance(size, str | bytes) or not hasattr(size, "__len__") or len(size) != 2:
        raise TypeError(f"size must be (width, height), not {size!r}")
    w = as_int("width", size[0], lo=1, hi=MAX_EDGE)
    h = as_int("height", size[1], lo=1, hi=MAX_EDGE)
    m = as_int("msaa", msaa, lo=0)
    if m not in MSAA_LEVELS:
        raise EnvshadeError(f"msaa must be one of {', '.join(map(str, MSAA_LEVELS))}, got {m}")
    fit = [k for k in MSAA_LEVELS if render_bytes(w, h, k) <= memory_budget()]
    check_memory(
        render_bytes(w, h, m),
        f"a {w}x{h} frame with msaa {m}",
        option="msaa" if fit else f"at msaa {m}, a square frame edge of",
        largest=max(fit) if fit else largest_fitting(lambda e: render_bytes(e, e, m)),
    )
    return w, h, m
