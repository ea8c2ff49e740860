"""Worker threads for the resampler's large NumPy/SciPy steps.

NumPy's copies and ufunc loops and SciPy's sparse products release the GIL on large arrays, so
a conversion split into a few big independent parts runs on several cores from plain threads.
The number of threads is ``ENVSHADE_THREADS`` if set (1 turns this off), else the CPUs this
process may use, at most 8 (the steps are bound by memory bandwidth beyond that). Results do
not depend on it: every part writes its own rows, and sums are combined in a fixed order.
"""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, TypeVar

from ..errors import EnvshadeError

T = TypeVar("T")

_MAX_THREADS = 8
_pool: ThreadPoolExecutor | None = None
_pool_size = 0
_pool_lock = threading.Lock()
_inside = threading.local()


def threads() -> int:
    """How many threads a step may use (see the module docstring)."""
    text = os.environ.get("ENVSHADE_THREADS", "").strip()
    if text:
        try:
            n = int(text)
        except ValueError:
            raise EnvshadeError(f"ENVSHADE_THREADS must be a whole number, got {text!r}") from None
        if n < 1:
            raise EnvshadeError(f"ENVSHADE_THREADS must be at least 1, got {n}")
        return min(n, _MAX_THREADS)
    try:
        n = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        n = os.cpu_count() or 1
    return max(1, min(n, _MAX_THREADS))


def _executor(n: int) -> ThreadPoolExecutor:
    global _pool, _pool_size
    with _pool_lock:
        if _pool is None or _pool_size != n:
            if _pool is not None:
                _pool.shutdown(wait=False)
            _pool = ThreadPoolExecutor(max_workers=n, thread_name_prefix="envshade")
            _pool_size = n
        return _pool


def _forget_pool() -> None:
    # A forked child has none of the parent's worker threads: start a new pool there.
    global _pool, _pool_size, _pool_lock
    _pool, _pool_size, _pool_lock = None, 0, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool)


def _call(task: Callable[[], T]) -> T:
    _inside.active = True
    try:
        return task()
    finally:
        _inside.active = False


def run(tasks: Sequence[Callable[[], T]]) -> list[T]:
    """Run ``tasks`` (independent callables) on this thread and up to threads() - 1 worker
    threads, each taking the next task not yet started (so unequal tasks balance out); their
    results in order. Serial when one thread is allowed, for a single task, and inside a
    task (no nesting). Every task has finished when this returns or raises (the error of
    the first task that failed)."""
    n = min(threads(), len(tasks))
    if n <= 1 or getattr(_inside, "active", False):
        return [task() for task in tasks]
    results: list[Any] = [None] * len(tasks)
    errors: dict[int, BaseException] = {}
    counter = itertools.count()  # next() on it is atomic under the GIL

    def work() -> None:
        while True:
            i = next(counter)
            if i >= len(tasks):
                return
            try:
                results[i] = tasks[i]()
            except BaseException as exc:  # re-raised below, after every task has finished
                errors[i] = exc

    pool = _executor(threads() - 1)
    futures: list[Future[None]] = [pool.submit(_call, work) for _ in range(n - 1)]
    try:
        _call(work)
    finally:
        for f in futures:
            f.result()
    if errors:
        raise errors[min(errors)]
    return results


def split(n: int, parts: int) -> list[slice]:
    """``n`` items as up to ``parts`` contiguous, nearly equal, non-empty slices."""
    parts = max(1, min(parts, n))
    cuts = [n * k // parts for k in range(parts + 1)]
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:], strict=True) if b > a]


def split_runs(runs: Sequence[slice], parts: int, min_rows: int = 1) -> list[list[slice]]:
    """Row runs ``runs`` (slices with start and stop) cut into up to ``parts`` groups of nearly
    equal total rows (pieces of at least ``min_rows`` rows), in order."""
    total = sum(r.stop - r.start for r in runs)
    parts = max(1, min(parts, total // max(min_rows, 1)))
    if parts == 1:
        return [list(runs)] if total else []
    bounds = [total * k // parts for k in range(1, parts)]
    groups: list[list[slice]] = [[]]
    done = 0
    for r in runs:
        start = r.start
        while start < r.stop:
            room = bounds[len(groups) - 1] - done if len(groups) < parts else r.stop - start
            take = min(r.stop - start, room)
            if take > 0:
                groups[-1].append(slice(start, start + take))
                start += take
                done += take
            if len(groups) < parts and done >= bounds[len(groups) - 1]:
                groups.append([])
    return [g for g in groups if g]
