"""Environment-map conversion speed: envshade vs py360convert (with OpenCV) in one run.

lat-long 2048x1024 -> cube 512 (bilinear; envshade with its anti-aliased, power-preserving
resampler on) and cube 512 -> lat-long 2048x1024, on the same input. envshade is timed warm
(its resampling matrix for the pair of shapes is cached after the first call, the way a tool
converting many maps of one size runs) and cold (first call, building the matrix).
py360convert caches its coordinate tables too (lru_cache), so its repeated calls are warm.

Run: .venv/bin/python bench/envmaps.py   (prints a Markdown table for bench/README.md)
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from envshade.envmap import LatLongMap, convert, resample_matrix
from envshade.io import read_image

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "hdri"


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
    import cv2  # noqa: F401  (py360convert takes its OpenCV fast path when cv2 imports)
    import py360convert

    src = read_image(SHARED / "sunset.hdr")
    # 2048 x 1024 input: the 1024 x 512 panorama upsampled (same content for both tools).
    src = np.repeat(np.repeat(src, 2, axis=0), 2, axis=1).astype(np.float32)
    env = LatLongMap(src)

    t0 = time.perf_counter()
    cube = convert(env, "cube", 512)
    cold_e2c = time.perf_counter() - t0
    t0 = time.perf_counter()
    back = convert(cube, "latlong", 1024)
    cold_c2e = time.perf_counter() - t0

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
    import os

    m = resample_matrix.cache_info()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"python {sys.version.split()[0]}, numpy {np.__version__}, {os.cpu_count()} CPUs, "
        f"load {load:.1f}, matrix cache {m.currsize}; medians of 9 alternating runs"
    )
    print()
    print("| conversion | envshade warm (s) | envshade cold (s) | py360convert (s) | ratio |")
    print("|---|---|---|---|---|")
    print(
        f"| lat-long 2048x1024 -> cube 512 | {ours_e2c:.4f} | {cold_e2c:.2f} | {peer_e2c:.4f} "
        f"| {peer_e2c / ours_e2c:.1f}x faster |"
    )
    print(
        f"| cube 512 -> lat-long 2048x1024 | {ours_c2e:.4f} | {cold_c2e:.2f} | {peer_c2e:.4f} "
        f"| {peer_c2e / ours_c2e:.1f}x faster |"
    )
    print()
    print(f"envshade power error: cube {perr_cube:.3f} %, back to lat-long {perr_back:.3f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
