"""Specular prefilter at the size ``envshade bake`` writes: 256^2, 9 mips, full-size panoramas.

Per-mip CPU time (of every thread) and wall time of ``prefilter_specular`` and, per mip with faces
>= 4 (lat-long rows >= 8), the mean / max relative luminance error against the brute force
(``lobe_reference``: the sum over every source texel) at ``--texels`` random texel centres
(every texel where there are fewer than twice as many). ``--upsample 2`` times a 2048 x 1024
source (the issue 21 goal: GGX <= 3 s); errors are skipped with ``--no-errors``.

    .venv/bin/python bench/specular.py studio ggx cube [--texels 1000] [--upsample 2]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from envshade.conventions import luminance
from envshade.envmap import LatLongMap
from envshade.io import load_env
from envshade.light import prefilter_specular
from envshade.light.lobes import lobe_reference

HDRI = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "hdri"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("panorama")
    ap.add_argument("model", choices=["ggx", "phong", "blinn"])
    ap.add_argument("layout", choices=["cube", "latlong"])
    ap.add_argument("--texels", type=int, default=1000)
    ap.add_argument("--upsample", type=int, default=1)
    ap.add_argument("--no-errors", action="store_true")
    args = ap.parse_args()
    env = load_env(HDRI / f"{args.panorama}.hdr")
    if args.upsample > 1:
        f = args.upsample
        env = LatLongMap(np.repeat(np.repeat(env.data, f, axis=0), f, axis=1))
    wall = time.perf_counter()
    marks = [(time.process_time(), wall)]
    out = prefilter_specular(
        env, 256, 9, args.model, layout=args.layout,
        progress=lambda done, total: marks.append((time.process_time(), time.perf_counter())),
    )  # fmt: skip
    wall = time.perf_counter() - wall
    cpu = " ".join(f"{b[0] - a[0]:.2f}" for a, b in zip(marks, marks[1:], strict=False))
    walls = " ".join(f"{b[1] - a[1]:.2f}" for a, b in zip(marks, marks[1:], strict=False))
    print(
        f"{args.panorama} {env.data.shape[1]}x{env.data.shape[0]} {args.model} {args.layout}: "
        f"CPU {marks[-1][0] - marks[0][0]:.2f} s (per mip {cpu}), wall {wall:.2f} s "
        f"(per mip {walls}); load {os.getloadavg()[0]:.1f}"
    )
    if args.no_errors:
        return
    rng = np.random.default_rng(0)
    for k, m in enumerate(out):
        rows = m.data.shape[0] if args.layout == "latlong" else 2 * m.data.shape[1]
        if rows < 8 or (args.model == "ggx" and k == 0):
            continue
        d = m.directions().reshape(-1, 3)
        n = d.shape[0]
        idx = np.arange(n) if n <= 2 * args.texels else rng.choice(n, args.texels, replace=False)
        ref = luminance(lobe_reference(env, d[idx], args.model, k, 9))
        rel = np.abs(luminance(m.data.reshape(-1, m.channels)[idx]) - ref) / ref
        print(f"  mip {k} {m.data.shape[:-1]}: mean {100 * rel.mean():.2f} %, "
              f"max {100 * rel.max():.2f} % ({idx.size} texels)", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
