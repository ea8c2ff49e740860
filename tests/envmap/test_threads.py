"""Conversions on several threads give the same bits as on one, every time; the thread
count and the part runner behave as documented."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from envshade.envmap import LatLongMap, PlanCache, convert, get_layout
from envshade.envmap.plan import build_plan
from envshade.errors import EnvshadeError
from envshade.io import read_image
from envshade.threads import THREADS_VAR, run_parts, split, thread_count
from tests.conftest import HDRI

# (target layout, size): symmetric plans (cube, lat-long, mirror ball: fixed texels written by
# several elements) and one without symmetry (paraboloid); each converted back to lat-long.
TARGETS = [("cube", 128), ("latlong", 96), ("mirrorball", 100), ("paraboloid", 64)]


def _conversions(env: LatLongMap) -> list[np.ndarray]:
    plans = PlanCache()  # (plans built under the thread count being tested)
    out = []
    for layout, size in TARGETS:
        there = convert(env, layout, size, plans=plans)
        out += [there.data, convert(there, "latlong", 128, plans=plans).data]
    return out


def test_threads_change_no_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    env = LatLongMap(read_image(HDRI / "sunset.hdr"))  # (the sun; levels halved in blocks)
    monkeypatch.setenv(THREADS_VAR, "1")
    one = _conversions(env)
    for threads in ("2", "3", "2"):
        monkeypatch.setenv(THREADS_VAR, threads)
        for a, b in zip(one, _conversions(env), strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b)


CASES = [  # (source, its shape, target, its shape): upsampling, so that the plan is symmetric
    ("latlong", (1, 64, 128), "cube", (6, 64, 64)),
    ("cube", (6, 32, 32), "latlong", (1, 128, 256)),
    ("mirrorball", (1, 64, 64), "latlong", (1, 128, 256)),
    ("latlong", (1, 32, 64), "latlong", (1, 64, 128)),
]


@pytest.mark.parametrize(("src", "src_shape", "dst", "dst_shape"), CASES)
def test_each_output_texel_has_one_writer(src: str, src_shape, dst: str, dst_shape) -> None:
    """What makes the threads deterministic: in a symmetric plan, each output texel is the
    target of exactly one (representative, element) pair; the rest go to the spare row."""
    key = (src, src_shape, dst, dst_shape, None, "bilinear", True)
    plan = build_plan(key)
    assert plan.images is not None
    targets = np.concatenate(plan.images.targets, axis=1).reshape(-1)
    written = targets[targets < plan.n_dst]
    valid = np.flatnonzero(get_layout(dst).valid(dst_shape))
    assert len(written) == len(np.unique(written)) == len(valid)
    assert np.array_equal(np.sort(written), valid)
    assert (targets[targets >= plan.n_dst] == plan.n_dst).all()
    if dst == "cube":  # (the diagonals of its faces are fixed by transposing elements)
        assert len(targets) > len(written)


def test_thread_count(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(THREADS_VAR, "3")
    assert thread_count() == 3 and len(split(10)) == 3 and len(split(2)) == 2
    assert [(s.start, s.stop) for s in split(7, 2)] == [(0, 3), (3, 7)]
    for bad in ("0", "-1", "two", "1.5"):
        monkeypatch.setenv(THREADS_VAR, bad)
        with pytest.raises(EnvshadeError, match=THREADS_VAR):
            thread_count()
    monkeypatch.delenv(THREADS_VAR)
    assert thread_count() >= 1


def test_run_parts_order_and_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(THREADS_VAR, "2")
    assert run_parts(lambda n: n * n, [1, 2, 3, 4]) == [1, 4, 9, 16]

    def fails_on_three(n: int) -> int:
        if n == 3:
            raise ValueError("part three")
        return n

    with pytest.raises(ValueError, match="part three"):
        run_parts(fails_on_three, [1, 2, 3])


def test_parts_of_parts_run_in_their_thread(monkeypatch: pytest.MonkeyPatch) -> None:
    """A part that splits again (a mip chain inside a tile of a prefilter) does not wait on
    the pool it runs in: with one pool thread, this would never return otherwise."""
    monkeypatch.setenv(THREADS_VAR, "2")  # (a pool of one thread)

    def outer(n: int) -> list[object]:
        return run_parts(lambda k: n * 10 + k, [1, 2, 3])

    result: list[object] = []
    job = threading.Thread(target=lambda: result.append(run_parts(outer, [1, 2, 3])), daemon=True)
    job.start()
    job.join(timeout=30)
    assert not job.is_alive(), "run_parts deadlocked on its own pool"
    assert result == [[[11, 12, 13], [21, 22, 23], [31, 32, 33]]]
