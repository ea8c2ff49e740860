"""Wall time of `envshade demo` (a fresh process each run)."""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main(runs: int = 3) -> None:
    exe = Path(sys.executable).with_name("envshade")
    times = []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(runs):
            t0 = time.perf_counter()
            subprocess.run([str(exe), "demo", "-o", d], check=True, capture_output=True)
            times.append(time.perf_counter() - t0)
    print(f"envshade demo: {min(times):.2f}-{max(times):.2f} s wall over {runs} runs")


if __name__ == "__main__":
    main()
