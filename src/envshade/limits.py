"""Bounded work: one memory budget that every size, level, order and sample option meets.

Work is refused *before* it starts when its estimate exceeds the budget. The budget is half of
the machine's memory (the smaller of physical memory and the cgroup limit), or what
``ENVSHADE_MAX_MEMORY`` says: bytes, or a number with a unit (``512M``, ``8G``, ``8GiB``).
The refusal is an :class:`~envshade.errors.EnvshadeError` (one line from the CLI, exit 2) that
names the estimate, the budget, and a value of the option that fits.
"""

from __future__ import annotations

import functools
import math
import os
import re
from collections.abc import Callable
from pathlib import Path

from .errors import EnvshadeError

#: Fraction of the machine's memory that one command may plan to use.
DEFAULT_FRACTION = 0.5

_UNITS = {"": 1, "b": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}


def _machine_memory() -> int:
    """Physical memory in bytes, capped by a cgroup v2/v1 limit when one is set."""
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    for limit_file in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(limit_file).read_text().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < total:
            total = int(text)
    return int(total)


def parse_size(text: str) -> int:
    """``"512M"``, ``"8GiB"``, ``"1e9"`` -> bytes. Raises EnvshadeError on anything else."""
    m = re.fullmatch(r"\s*([0-9.eE+]+)\s*([kKmMgGtTbB]?)(?:i?[bB])?\s*", text)
    value = float("nan")
    if m:
        try:
            value = float(m.group(1)) * _UNITS[m.group(2).lower()]
        except ValueError:
            pass
    if not (math.isfinite(value) and value > 0):
        raise EnvshadeError(
            f"ENVSHADE_MAX_MEMORY={text!r} is not a size: give bytes or a number with K, M or G"
        )
    return int(value)


@functools.cache
def _budget_for(env_value: str | None) -> int:
    if env_value:
        return parse_size(env_value)
    return int(_machine_memory() * DEFAULT_FRACTION)


def memory_budget() -> int:
    """The memory budget in bytes (``ENVSHADE_MAX_MEMORY``, else half of the machine's memory)."""
    return _budget_for(os.environ.get("ENVSHADE_MAX_MEMORY"))


def format_bytes(n: float) -> str:
    """1536 -> '1.5 KiB'; for messages."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"  # pragma: no cover


def largest_fitting(
    estimate: Callable[[int], float], lo: int = 1, hi: int = 1 << 40, budget: float | None = None
) -> int | None:
    """The largest whole ``v`` in ``[lo, hi]`` with ``estimate(v) <= budget``, or None.

    ``estimate`` must not decrease with ``v`` (bytes as a function of a size, level or order);
    found by doubling and bisection, about 2 log2(v) calls.
    """
    limit = memory_budget() if budget is None else budget
    if not estimate(lo) <= limit:
        return None
    good, bad = lo, None
    step = 1
    while bad is None:  # doubling: find a value that does not fit
        probe = min(hi, good + step)
        if estimate(probe) <= limit:
            good = probe
            if probe == hi:
                return hi
            step *= 2
        else:
            bad = probe
    while bad - good > 1:
        mid = (good + bad) // 2
        if estimate(mid) <= limit:
            good = mid
        else:
            bad = mid
    return good


def check_memory(
    estimate: float,
    what: str,
    *,
    option: str | None = None,
    fits: Callable[[float], float] | None = None,
    largest: float | None = None,
    estimate_of: Callable[[int], float] | None = None,
    lo: int = 1,
) -> None:
    """Refuse work whose estimated memory exceeds the budget, before it starts.

    Parameters
    ----------
    estimate : float
        Bytes the work is expected to hold at its peak.
    what : str
        What the work is, for the message ("a 20000 px cube map").
    option : str, optional
        The option that sized it ("--size", ``size=``), named in the hint.
    fits : callable, optional
        ``fits(budget_bytes) -> value``: the largest value of ``option`` that fits the budget,
        named in the message.
    largest : float, optional
        The largest value that fits, when the caller already knows it (instead of ``fits``).
    estimate_of : callable, optional
        ``estimate_of(value) -> bytes`` for whole values of ``option`` (non-decreasing): the
        largest value from ``lo`` up that fits is found by :func:`largest_fitting`.
    """
    budget = memory_budget()
    if math.isfinite(estimate) and estimate <= budget:
        return
    hint = ""
    if fits is not None:
        largest = fits(budget)
    elif estimate_of is not None:
        largest = largest_fitting(estimate_of, lo, budget=budget)
    if option and largest is not None:
        shown = int(largest) if float(largest).is_integer() else f"{largest:.3g}"
        hint = f"; {option} {shown} fits"
    elif option and estimate_of is not None:
        hint = f"; no value of {option} fits"
    raise EnvshadeError(
        f"{what} needs about {format_bytes(estimate)}, more than the memory budget of "
        f"{format_bytes(budget)} (set ENVSHADE_MAX_MEMORY to change it){hint}"
    )
