"""Environment-map conversion speed: envshade vs py360convert (with OpenCV) in one run.

lat-long 2048x1024 -> cube 512 (bilinear; envshade with its anti-aliased, power-preserving
resampler on) and cube 512 -> lat-long 2048x1024, on the same input.

* first call: each conversion once in a fresh Python process (imports and reading the input
  not counted), the way `envshade convert` runs; py360convert likewise (its coordinate tables
  are lru-cached, so its first call builds them too). Medians of FIRST_RUNS processes of
  each, the four kinds in turn.
* second call (envshade only): the same conversion again in that fresh process. These two
  conversions use symmetric plans (envshade.envmap._symmetry): the first call builds the
  plan and keeps it in envshade's in-memory LRU cache, the second reuses it and the
  plan's scratch arrays.
* warm: medians of 9 alternating calls in this process (py360convert's tables cached; envshade's
  plan cached: its warm calls build the source's mip levels and do one sparse product).

* probes (envshade only: py360convert has no probe layouts): lat-long 2048x1024 -> each probe
  layout at 512, and that probe back to lat-long 2048x1024, first calls in fresh processes
  (medians of PROBE_RUNS).

Run: .venv/bin/python bench/envmaps.py   (prints Markdown tables for bench/README.md)
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "hdri"
FIRST_RUNS = 9
PROBE_RUNS = 3
PROBES = ("mirrorball", "angular", "spheremap", "paraboloid", "octahedral")


def source() -> np.ndarray:
    from envshade.io import read_image

    src = read_image(SHARED / "sunset.hdr")
    # 2048 x 1024 input: the 1024 x 512 panorama upsampled (same content for both tools).
    return np.repeat(np.repeat(src, 2, axis=0), 2, axis=1).astype(np.float32)


def probe_calls(layout: str, folder: str) -> tuple[float, float]:
    """lat-long -> ``layout`` 512 and back to lat-long 2048x1024, first calls (this process)."""
    from envshade.envmap import LatLongMap, convert

    env = LatLongMap(np.load(Path(folder) / "src.npy"))
    t0 = time.perf_counter()
    probe = convert(env, layout, 512)
    t1 = time.perf_counter()
    convert(probe, "latlong", 1024)
    return t1 - t0, time.perf_counter() - t1


def first_call(what: str, folder: str) -> tuple[float, float]:
    """One conversion in this (fresh) process, and the second (envshade; 0 for the peer);
    input arrays come from ``folder``."""
    src = np.load(Path(folder) / "src.npy")
    cube = np.load(Path(folder) / "cube.npy")
    if what.startswith("peer"):
        import cv2  # noqa: F401  (py360convert takes its OpenCV fast path when cv2 imports)
        import py360convert

        faces = [np.ascontiguousarray(f) for f in cube]
        t0 = time.perf_counter()
        if what == "peer-e2c":
            py360convert.e2c(src, 512, mode="bilinear", cube_format="list")
        else:
            py360convert.c2e(faces, 1024, 2048, mode="bilinear", cube_format="list")
        return time.perf_counter() - t0, 0.0
    from envshade.envmap import CubeMap, LatLongMap, convert

    env = LatLongMap(src) if what == "e2c" else CubeMap(cube)
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        convert(env, "cube", 512) if what == "e2c" else convert(env, "latlong", 1024)
        times.append(time.perf_counter() - t0)
    return times[0], times[1]


def fresh(whats: tuple[str, ...], folder: str) -> dict[str, tuple[float, float]]:
    """Median first- and second-call times over FIRST_RUNS fresh processes of each of
    ``whats``, run in turn (so that the machine's drifts hit all alike)."""
    times: dict[str, list[float]] = {w: [] for w in whats}
    seconds: dict[str, list[float]] = {w: [] for w in whats}
    for _ in range(FIRST_RUNS):
        for what in whats:
            res = subprocess.run(
                [sys.executable, __file__, "--first", what, folder],
                check=True,
                capture_output=True,
                text=True,
            )
            first, second = res.stdout.strip().splitlines()[-1].split()
            times[what].append(float(first))
            seconds[what].append(float(second))
    return {w: (statistics.median(times[w]), statistics.median(seconds[w])) for w in whats}


def timeit_pair(
    a: Callable[[], object], b: Callable[[], object], repeat: int = 9
) -> tuple[float, float]:
    """Median times of a and b, run alternately so that machine load hits both alike."""
    a()
    b()
    ta, tb = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        a()
        ta.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        b()
        tb.append(time.perf_counter() - t0)
    return statistics.median(ta), statistics.median(tb)


def main() -> int:
    import cv2  # noqa: F401
    import py360convert

    from envshade.envmap import LatLongMap, _parallel, convert

    src = source()
    env = LatLongMap(src)
    cube = convert(env, "cube", 512)
    back = convert(cube, "latlong", 1024)
    with tempfile.TemporaryDirectory() as folder:
        np.save(Path(folder) / "src.npy", src)
        np.save(Path(folder) / "cube.npy", np.asarray(cube.data))
        first = fresh(("e2c", "peer-e2c", "c2e", "peer-c2e"), folder)
        probes = {}
        for layout in PROBES:
            runs = [
                subprocess.run(
                    [sys.executable, __file__, "--probe", layout, folder],
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout.split()
                for _ in range(PROBE_RUNS)
            ]
            probes[layout] = [statistics.median(float(r[k]) for r in runs) for k in (0, 1)]

    faces = [np.ascontiguousarray(f) for f in py360convert.e2c(src, 512, cube_format="list")]
    ours_e2c, peer_e2c = timeit_pair(
        lambda: convert(env, "cube", 512),
        lambda: py360convert.e2c(src, 512, mode="bilinear", cube_format="list"),
    )
    ours_c2e, peer_c2e = timeit_pair(
        lambda: convert(cube, "latlong", 1024),
        lambda: py360convert.c2e(faces, 1024, 2048, mode="bilinear", cube_format="list"),
    )
    p0 = env.power()
    perr_cube = np.abs(cube.power() / p0 - 1).max() * 100
    perr_back = np.abs(back.power() / p0 - 1).max() * 100
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs, "
        f"envshade threads {_parallel.threads()}, "
        f"load {load:.1f}; first call: median of {FIRST_RUNS} fresh processes; "
        "warm: medians of 9 alternating runs"
    )
    print()
    print(
        "| conversion | envshade first call (s) | py360convert first call (s) | ratio "
        "| envshade warm (s) | py360convert warm (s) | ratio |"
    )
    print("|---|---|---|---|---|---|---|")
    rows = (
        ("lat-long 2048x1024 -> cube 512", "e2c", ours_e2c, peer_e2c),
        ("cube 512 -> lat-long 2048x1024", "c2e", ours_c2e, peer_c2e),
    )
    for name, key, ours, peer in rows:
        f_ours, f_peer = first[key][0], first[f"peer-{key}"][0]
        print(
            f"| {name} | {f_ours:.3f} | {f_peer:.3f} | {_ratio(f_peer, f_ours)} "
            f"| {ours:.3f} | {peer:.3f} | {_ratio(peer, ours)} |"
        )
    print()
    print(
        f"envshade second call (reuses the cached plan): e2c {first['e2c'][1]:.3f} s, "
        f"c2e {first['c2e'][1]:.3f} s"
    )
    print(f"envshade power error: cube {perr_cube:.4f} %, back to lat-long {perr_back:.4f} %")
    print()
    print(f"Probes (envshade only; first calls, medians of {PROBE_RUNS} fresh processes):")
    print()
    print("| layout | lat-long 2048x1024 -> 512 (s) | 512 -> lat-long 2048x1024 (s) |")
    print("|---|---|---|")
    for layout, (there, back_t) in probes.items():
        print(f"| {layout} | {there:.3f} | {back_t:.3f} |")
    return 0


def _ratio(peer: float, ours: float) -> str:
    r = peer / ours
    return f"{r:.2f}x faster" if r >= 1 else f"{1 / r:.2f}x slower"


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--first":
        print(*first_call(sys.argv[2], sys.argv[3]))
        raise SystemExit(0)
    if len(sys.argv) == 4 and sys.argv[1] == "--probe":
        print(*probe_calls(sys.argv[2], sys.argv[3]))
        raise SystemExit(0)
    raise SystemExit(main())
