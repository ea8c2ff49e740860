"""Benchmark of envshade.capture beside OpenCV on one bracket of 7 photos.

The synthetic 400 x 300 bracket of tests/capture/synth.py (venice.hdr), and the same photos
upsampled 4x (1600 x 1200, pixel repetition) for the merge. envshade: recover_response
(Debevec & Malik gsolve), merge_exposures, find_ball (Hough + sub-pixel rim fit); OpenCV:
createCalibrateDebevec, createMergeDebevec, HoughCircles alone. Best of ``--repeat`` runs, wall
seconds; the accuracy of each against the true radiance is printed beside.

    .venv/bin/python bench/capture.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.capture import synth  # noqa: E402

from envshade import capture  # noqa: E402


def best(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def scaled_median_error(est: np.ndarray, true: np.ndarray) -> float:
    ratio = est / true
    return float(np.median(np.abs(ratio / np.median(ratio) - 1.0)))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    sc = synth.scene("venice")
    imgs = synth.photos(sc)
    t = np.array([float(x) for x in synth.TIMES])
    t32 = t.astype(np.float32)
    big = np.repeat(np.repeat(imgs, 4, axis=1), 4, axis=2)
    big_true = np.repeat(np.repeat(sc.radiance, 4, axis=0), 4, axis=1)
    rows = []
    s, g = best(lambda: capture.recover_response(imgs, t), args.repeat)
    rows.append(("response", "envshade gsolve", s))
    s2, cal = best(lambda: cv2.createCalibrateDebevec().process(list(imgs), t32), args.repeat)
    rows.append(("response", "OpenCV CalibrateDebevec", s2))
    s, rad = best(lambda: capture.merge_exposures(big, t, g), args.repeat)
    rows.append(
        ("merge 1600x1200", f"envshade (error {scaled_median_error(rad, big_true):.4f})", s)
    )
    s, peer = best(lambda: cv2.createMergeDebevec().process(list(big), t32, cal), args.repeat)
    err = scaled_median_error(peer, big_true)
    rows.append(("merge 1600x1200", f"OpenCV MergeDebevec (error {err:.4f})", s))
    small = capture.merge_exposures(imgs, t, g)
    s, ball = best(lambda: capture.find_ball(small), args.repeat)
    off = max(abs(a - b) for a, b in zip(ball, synth.BALL, strict=True))
    rows.append(("ball 400x300", f"envshade find_ball (off {off:.3f} px)", s))
    s, hit = best(lambda: capture.find_ball(small, refine=False), args.repeat)
    off = max(abs(a - b) for a, b in zip(hit, synth.BALL, strict=True))
    rows.append(("ball 400x300", f"OpenCV HoughCircles alone (off {off:.3f} px)", s))
    print("| task | implementation | seconds |\n| --- | --- | --- |")
    for task, impl, sec in rows:
        print(f"| {task} | {impl} | {sec:.4f} |")


if __name__ == "__main__":
    main()
