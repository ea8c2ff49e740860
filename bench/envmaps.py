"""Environment-map conversion speed: envshade vs py360convert (with OpenCV) in one run.

lat-long H x 2H -> cube 512 (bilinear; envshade with its anti-aliased, power-preserving
resampler on) and cube 512 -> lat-long 2048 x 1024, from sources of 2048, 4096 and 8192
columns (sunset.hdr repeated), the same input for both tools.

* first call: one conversion in a fresh Python process (imports and reading the input not
  counted), the way ``envshade convert`` runs; py360convert likewise (its first call builds its
  lru-cached coordinate tables). Rounds of fresh processes, envshade and py360convert back to
  back, the one that goes first alternating between rounds.
* warm: calls in this process (py360convert's tables cached, envshade's plan cached), in pairs
  whose order alternates (ABBA), so that a drift of the machine's speed hits both alike.
* ratio: the median of the per-pair (per-round) ratios envshade / py360convert, with their
  quartiles: this 2-core VM's speed drifts by up to 2x within minutes, and a ratio of two
  separate medians carries that drift, a ratio within a pair much less of it.
* probes (envshade only: py360convert has none): lat-long 2048 x 1024 -> each probe layout at
  512 and back to lat-long 2048 x 1024, first calls in fresh processes.

Run: .venv/bin/python bench/envmaps.py [--quick]   (prints Markdown tables for bench/README.md)
Set PYTHONPATH to another checkout's src/ to time that version with the same script.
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
WIDTHS = (2048, 4096, 8192)
PROBES = ("mirrorball", "angular", "spheremap", "paraboloid", "octahedral")


def source(width: int) -> np.ndarray:
    from envshade.io import read_image

    src = read_image(SHARED / "sunset.hdr")  # 1024 x 512, repeated to the width asked
    k = width // src.shape[1]
    return np.ascontiguousarray(np.repeat(np.repeat(src, k, axis=0), k, axis=1), np.float32)


def first_call(what: str, width: int, folder: str) -> tuple[float, float]:
    """One conversion in this (fresh) process: e2c, c2e, peer-e2c or peer-c2e; wall and CPU
    seconds."""
    src = np.load(Path(folder) / f"src{width}.npy") if "e2c" in what else None
    cube = np.load(Path(folder) / "cube.npy") if "c2e" in what else None
    if what.startswith("peer"):
        import cv2  # noqa: F401  (py360convert takes its OpenCV path when cv2 imports)
        import py360convert

        faces = None if cube is None else [np.ascontiguousarray(f) for f in cube]
        t0, c0 = time.perf_counter(), time.process_time()
        if what == "peer-e2c":
            py360convert.e2c(src, 512, mode="bilinear", cube_format="list")
        else:
            py360convert.c2e(faces, 1024, 2048, mode="bilinear", cube_format="list")
        return time.perf_counter() - t0, time.process_time() - c0
    from envshade.envmap import CubeMap, LatLongMap, convert

    env = LatLongMap(src) if what == "e2c" else CubeMap(cube)
    t0, c0 = time.perf_counter(), time.process_time()
    convert(env, "cube", 512) if what == "e2c" else convert(env, "latlong", 1024)
    return time.perf_counter() - t0, time.process_time() - c0


def probe_calls(layout: str, folder: str) -> tuple[float, float]:
    """lat-long 2048 -> ``layout`` 512 and back to lat-long 2048 x 1024, first calls."""
    from envshade.envmap import LatLongMap, convert

    env = LatLongMap(np.load(Path(folder) / "src2048.npy"))
    t0 = time.perf_counter()
    probe = convert(env, layout, 512)
    t1 = time.perf_counter()
    convert(probe, "latlong", 1024)
    return t1 - t0, time.perf_counter() - t1


def _run(*args: str) -> list[float]:
    res = subprocess.run([sys.executable, __file__, *args], check=True, capture_output=True,
                         text=True)  # fmt: skip
    return [float(v) for v in res.stdout.split()]


def fresh(pairs: list[tuple[str, str, int]], runs: int, folder: str) -> dict:
    """For each (ours, peer, width): per-round first-call (wall, CPU) times of both, over
    ``runs`` rounds of fresh processes; within a round, who goes first alternates."""
    times: dict = {p: ([], []) for p in pairs}
    for r in range(runs):
        for ours, peer, width in pairs:
            order = ((0, ours), (1, peer)) if r % 2 == 0 else ((1, peer), (0, ours))
            for k, what in order:
                times[(ours, peer, width)][k].append(_run("--first", what, str(width), folder))
    return times


def alternate(a: Callable[[], object], b: Callable[[], object], repeat: int) -> tuple:
    """Wall and CPU times of ``repeat`` pairs of calls of a and b, in ABBA order (each list
    [(wall, CPU), ...]), after one call of each."""
    a()
    b()
    times: tuple[list, list] = ([], [])
    for r in range(repeat):
        for k in (0, 1) if r % 2 == 0 else (1, 0):
            t0, c0 = time.perf_counter(), time.process_time()
            (a, b)[k]()
            times[k].append((time.perf_counter() - t0, time.process_time() - c0))
    return times


def _cells(ours: list, peer: list) -> str:
    """Median wall (s) of both, median (quartiles) of the pair ratios; then the same of CPU."""
    out = []
    for m in (0, 1):
        o, p = [t[m] for t in ours], [t[m] for t in peer]
        q = statistics.quantiles([x / y for x, y in zip(o, p, strict=True)], n=4)
        med = statistics.median([x / y for x, y in zip(o, p, strict=True)])
        out.append(f"{statistics.median(o):.3f} / {statistics.median(p):.3f} | {med:.2f} "
                   f"({q[0]:.2f}-{q[2]:.2f})")  # fmt: skip
    return " | ".join(out)


def main(quick: bool) -> int:
    import cv2  # noqa: F401
    import py360convert

    from envshade.envmap import LatLongMap, convert

    runs = 3 if quick else 9
    widths = WIDTHS[:1] if quick else WIDTHS
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        srcs = {w: source(w) for w in widths}
        for w, s in srcs.items():
            np.save(Path(folder) / f"src{w}.npy", s)
        cube = convert(LatLongMap(srcs[2048]), "cube", 512)
        np.save(Path(folder) / "cube.npy", np.asarray(cube.data))
        pairs = [("e2c", "peer-e2c", w) for w in widths] + [("c2e", "peer-c2e", 2048)]
        first = fresh(pairs, runs, folder)
        probes = {}
        for lay in PROBES:
            there_back = [_run("--probe", lay, folder) for _ in range(max(1, runs // 2))]
            probes[lay] = [statistics.median(v) for v in zip(*there_back, strict=True)]
    faces = [np.ascontiguousarray(f) for f in np.asarray(cube.data)]
    for w in widths:
        env, src = LatLongMap(srcs[w]), srcs[w]
        warm = alternate(
            lambda env=env: convert(env, "cube", 512),
            lambda src=src: py360convert.e2c(src, 512, mode="bilinear", cube_format="list"),
            {2048: 24, 4096: 12}.get(w, 6),
        )
        rows.append((f"lat-long {w}x{w // 2} -> cube 512", first[pairs[widths.index(w)]], warm))
    warm = alternate(
        lambda: convert(cube, "latlong", 1024),
        lambda: py360convert.c2e(faces, 1024, 2048, mode="bilinear", cube_format="list"),
        24,
    )
    rows.append(("cube 512 -> lat-long 2048x1024", first[pairs[-1]], warm))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs, "
          f"load {load:.1f}; first call: {runs} rounds of fresh processes; warm: 24 pairs "
          "(4096: 12, 8192: 6) of calls, ABBA; envshade / py360convert median times (s), "
          "then the median (quartiles) of the per-pair ratios (under 1: envshade faster); "
          "wall clock, then CPU time (time.process_time)")  # fmt: skip
    print()
    print("| conversion | first: wall (s) | ratio | CPU (s) | ratio "
          "| warm: wall (s) | ratio | CPU (s) | ratio |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for name, (first_ours, first_peer), (warm_ours, warm_peer) in rows:
        print(f"| {name} | {_cells(first_ours, first_peer)} | {_cells(warm_ours, warm_peer)} |")
    print()
    print("| probe layout | lat-long 2048x1024 -> 512 (s) | 512 -> lat-long 2048x1024 (s) |")
    print("|---|---|---|")
    for layout, (there, back) in probes.items():
        print(f"| {layout} | {there:.3f} | {back:.3f} |")
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--first":
        print(*first_call(sys.argv[2], int(sys.argv[3]), sys.argv[4]))
        raise SystemExit(0)
    if len(sys.argv) == 4 and sys.argv[1] == "--probe":
        print(*probe_calls(sys.argv[2], sys.argv[3]))
        raise SystemExit(0)
    raise SystemExit(main("--quick" in sys.argv))
