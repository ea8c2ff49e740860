"""Work split over the machine's cores: a few large parts, run in threads.

NumPy and SciPy release the GIL inside large array operations (ufuncs, ``take``, ``put``,
sparse products, BLAS), so a job cut into a few parts of a millisecond or more runs in
parallel on threads without copying its arrays; many small calls would only trade the GIL.
The parts of one job are run by :func:`run_parts`: the first in the calling thread, the others
on a shared pool, and the results come back in order (an exception in any part is raised). A
part that itself splits its work runs those parts in its own thread (no pool thread waits on
the pool).

The thread count is the CPUs this process may use, or ``ENVSHADE_THREADS`` when it is set (a
positive integer; 1 runs everything in the calling thread: a Dask worker of a batch gets 1,
since its machine's other CPUs run other workers).
"""

from __future__ import annotations

import functools
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from .errors import EnvshadeError

__all__ = ["THREADS_VAR", "cpus", "thread_count", "run_parts", "split"]

T = TypeVar("T")
#: The environment variable that sets the thread count.
THREADS_VAR = "ENVSHADE_THREADS"
_PREFIX = "envshade-part"


def cpus() -> int:
    """The CPUs this process may run on (its affinity)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def thread_count() -> int:
    """Threads a job may use: ``ENVSHADE_THREADS`` or :func:`cpus`."""
    text = os.environ.get(THREADS_VAR, "").strip()
    if text:
        if not text.isdigit() or int(text) < 1:
            raise EnvshadeError(f"{THREADS_VAR} must be a positive integer, not {text!r}")
        return int(text)
    return cpus()


@functools.lru_cache(maxsize=4)
def _pool(workers: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(workers, thread_name_prefix=_PREFIX)


def run_parts(fn: Callable[[T], object], parts: Sequence[T]) -> list[object]:
    """``[fn(p) for p in parts]``, the parts after the first on the shared pool."""
    nested = threading.current_thread().name.startswith(_PREFIX)  # (a part of a part: here)
    if len(parts) <= 1 or nested or thread_count() == 1:
        return [fn(p) for p in parts]
    futures = [_pool(max(1, thread_count() - 1)).submit(fn, p) for p in parts[1:]]
    try:
        first = fn(parts[0])
    finally:  # (no part still writing when this returns or raises)
        done = [f.exception() for f in futures]
    for error in done:
        if error is not None:
            raise error
    return [first] + [f.result() for f in futures]


def split(n: int, parts: int | None = None) -> list[slice]:
    """``range(n)`` cut into ``parts`` (default the thread count) nearly equal slices; fewer
    when n is small (none empty)."""
    k = max(1, min(n, thread_count() if parts is None else parts))
    edges = [n * i // k for i in range(k + 1)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True) if b > a]
