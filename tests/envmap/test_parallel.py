"""Worker threads (envshade.envmap._parallel): settings, splitting, and results that do not
depend on the number of threads."""

from __future__ import annotations

import importlib
import os
import signal
import threading
import time

import numpy as np
import pytest

from envshade import EnvshadeError
from envshade.envmap import CubeMap, LatLongMap, _parallel, convert, get_layout

conv = importlib.import_module("envshade.envmap.convert")


def test_threads_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ENVSHADE_THREADS", "3")
    assert _parallel.threads() == 3
    monkeypatch.setenv("ENVSHADE_THREADS", "100")
    assert _parallel.threads() == 8
    monkeypatch.delenv("ENVSHADE_THREADS")
    assert 1 <= _parallel.threads() <= 8
    for bad in ("0", "-2", "two"):
        monkeypatch.setenv("ENVSHADE_THREADS", bad)
        with pytest.raises(EnvshadeError, match="ENVSHADE_THREADS"):
            _parallel.threads()


@pytest.mark.parametrize("n, parts", [(0, 2), (1, 4), (7, 2), (10, 3), (5, 8)])
def test_split_covers_in_order(n: int, parts: int) -> None:
    sl = _parallel.split(n, parts)
    got = [i for s in sl for i in range(n)[s]]
    assert got == list(range(n))
    assert len(sl) <= max(parts, 1) and all(s.stop > s.start for s in sl)
    sizes = [s.stop - s.start for s in sl]
    assert not sizes or max(sizes) - min(sizes) <= 1


@pytest.mark.parametrize("parts, min_rows", [(1, 1), (2, 1), (3, 1), (4, 50), (2, 1000)])
def test_split_runs_covers_in_order(parts: int, min_rows: int) -> None:
    runs = [slice(0, 37), slice(60, 61), slice(100, 180)]
    groups = _parallel.split_runs(runs, parts, min_rows)
    rows = [i for g in groups for s in g for i in range(s.start, s.stop)]
    assert rows == [i for s in runs for i in range(s.start, s.stop)]
    assert 1 <= len(groups) <= parts
    if len(groups) > 1:
        totals = [sum(s.stop - s.start for s in g) for g in groups]
        assert max(totals) - min(totals) <= 1 and min(totals) >= min_rows


def test_run_order_exceptions_and_nesting(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ENVSHADE_THREADS", "2")
    names: list[str] = []

    def task(k: int) -> int:
        names.append(threading.current_thread().name)
        time.sleep(0.02)  # (long enough for both threads to take tasks)
        # Nested runs are serial (no deadlock, same results).
        return k + sum(_parallel.run([lambda: 1, lambda: 2]))

    assert _parallel.run([lambda k=k: task(k) for k in range(6)]) == [3, 4, 5, 6, 7, 8]
    assert len(set(names)) == 2  # this thread and one worker, taking tasks as they go

    done = threading.Event()

    def slow() -> None:
        done.wait(0.2)
        done.set()

    def boom() -> None:
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        _parallel.run([boom, slow])
    assert done.is_set()  # the other part had finished before the error was raised


def _maps() -> list[tuple[object, str, int]]:
    rng = np.random.default_rng(5)
    ll = LatLongMap(rng.random((256, 512, 3), dtype=np.float32) + 0.1)
    cube = CubeMap(rng.random((6, 128, 128, 3), dtype=np.float32) + 0.1)
    return [
        (ll, "cube", 160),  # symmetric, downsampling
        (ll, "cube", 149),  # symmetric, odd size (images share rows: written in order)
        (cube, "latlong", 256),  # symmetric, upsampling
        (ll, "hcross", 64),  # general resampler (threaded level building)
        (cube, "latlong", 100),  # general, odd lat-long width
    ]


def test_results_do_not_depend_on_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    outs = {}
    for nt in ("1", "2", "3"):
        monkeypatch.setenv("ENVSHADE_THREADS", nt)
        conv.clear_plan_cache()
        outs[nt] = [np.asarray(convert(env, layout, size).data) for env, layout, size in _maps()]
        # and again with the cached plans (scratch arrays reused)
        again = [np.asarray(convert(env, layout, size).data) for env, layout, size in _maps()]
        for a, b in zip(outs[nt], again, strict=True):
            np.testing.assert_array_equal(a, b)
    for nt in ("2", "3"):
        for a, b in zip(outs["1"], outs[nt], strict=True):
            np.testing.assert_array_equal(a, b)
    conv.clear_plan_cache()


@pytest.mark.parametrize("name", ["latlong", "cube", "hcross", "mirrorball", "octahedral"])
def test_pad_ring_is_the_border_of_the_pad_table(name: str) -> None:
    geo = get_layout(name)
    shape = geo.shape(12)
    table = geo.pad_table(shape)
    top, bottom, left, right = geo.pad_ring(shape)
    np.testing.assert_array_equal(top, table[:, 0])
    np.testing.assert_array_equal(bottom, table[:, -1])
    np.testing.assert_array_equal(left, table[:, 1:-1, 0])
    np.testing.assert_array_equal(right, table[:, 1:-1, -1])


@pytest.mark.parametrize("name, size", [("cube", 9), ("latlong", 8)])
def test_directions_and_sizes_at_rows_match_the_whole_map(name: str, size: int) -> None:
    geo = get_layout(name)
    shape = geo.shape(size)
    rows = np.random.default_rng(1).permutation(int(np.prod(shape)))[:50]
    rows = np.concatenate([np.sort(rows[:25]), rows[25:]])  # sorted runs and scattered rows
    np.testing.assert_array_equal(
        conv._dst_dirs(geo, shape, rows), conv._dst_dirs(geo, shape, None)[rows]
    )
    np.testing.assert_array_equal(
        conv._dst_size(geo, shape, rows), conv._dst_size(geo, shape, None)[rows]
    )


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_forked_child_gets_its_own_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    """A child forked after the pool started has none of its threads: it must start new ones
    (a stale pool would leave the child's tasks queued for ever)."""
    monkeypatch.setenv("ENVSHADE_THREADS", "2")
    assert _parallel.run([lambda: 1, lambda: 2]) == [1, 2]  # the parent's pool is running
    pid = os.fork()
    if pid == 0:  # the child: exit 0 only if the threaded run completes
        code = 1
        try:
            signal.alarm(20)
            code = 0 if _parallel.run([lambda: 3, lambda: 4]) == [3, 4] else 1
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0
