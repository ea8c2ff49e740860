"""First frame of ``envshade view`` (issue 15: a 100k-triangle teapot and a 2048x1024 map
within 2 s), side by side with ``envshade render`` of the same options in the same run.

viewer: headless Chromium (SwiftShader on CPU-only machines, as the tests run it) opens the
page of an already started ``envshade view --no-browser``, first in fresh browsers (a new
process and profile per load: what a user's ``envshade view`` usually starts), then several
times in one running browser. The time is from navigation start to the first frame's pixels
read back (the page's own ``first frame`` mark; Selenium's wall time, which adds its polling,
beside it), and to the first anti-aliased frame's (under SwiftShader the viewer draws a quick
frame without multisampling first: progressive anti-aliasing), with the anti-aliased frame's
own time and the GPU and renderer processes' CPU seconds.
peer: ``envshade render`` of the same options in a fresh process (import, load, draw, write).
The map is sunset.hdr resampled to 2048x1024 by ``envshade convert``.

Usage: python bench/viewer.py [--size WxH] [--detail N] [--runs N] [--cold N]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ENVSHADE = str(Path(sys.executable).with_name("envshade"))
SHARED = Path(__file__).resolve().parents[2] / "shared" / "data" / "hdri"
FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--window-size=1400,1000",
]


def chrome(profile: str):  # type: ignore[no-untyped-def]
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    for f in [*FLAGS, f"--user-data-dir={profile}"]:
        opts.add_argument(f)
    opts.binary_location = shutil.which("chromium") or "chromium"
    return webdriver.Chrome(options=opts, service=Service(shutil.which("chromedriver")))


#: The page's own marks (ms since navigation) and each request's (start, first byte, end).
TIMELINE = """
const res = performance.getEntriesByType('resource').map((e) => [
  e.name.replace(location.origin + '/', ''), e.startTime, e.responseStart, e.responseEnd]);
const nav = performance.getEntriesByType('navigation')[0];
return {marks: window.envshade.marks, resources: res,
        html: [0, nav.responseStart, nav.responseEnd]};
"""


def print_timeline(t: dict[str, Any]) -> None:
    """Where the first frame's time went: requests (sent, first byte, done) and page marks."""
    rows = [("index.html", *t["html"])] + [tuple(r) for r in t["resources"]]
    print("  request                         sent   1st byte   done  (ms since navigation)")
    for name, start, first, end in rows:
        print(f"  {name[:30]:30s} {start:6.0f} {first:8.0f} {end:8.0f}")
    print("  page marks: " + ", ".join(f"{k} {v:.0f}" for k, v in t["marks"].items()))


def browser_cpu(profile: str) -> dict[str, float]:
    """CPU seconds (user + system) so far of each kind of Chromium process using PROFILE
    (browser, renderer, gpu-process, ...), read from /proc."""
    out: dict[str, float] = {}
    tick = os.sysconf("SC_CLK_TCK")
    for proc in Path("/proc").iterdir():
        try:
            # (Chromium's child processes rewrite their command line as one string)
            cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").split()
            if not any(profile.encode() in c for c in cmd):
                continue
            kind = next((c[7:].decode() for c in cmd if c.startswith(b"--type=")), "browser")
            fields = (proc / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        out[kind] = out.get(kind, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def page_load(d: Any, url: str, profile: str) -> dict[str, Any]:
    """Navigate to URL and wait for the first frame: Selenium's wall time, the page's own
    "first frame" mark (ms since navigation start: no polling latency), the frame's time, the
    GPU and renderer processes' CPU seconds during the load, and the page's timeline."""
    d.get("about:blank")
    cpu0 = browser_cpu(profile)
    t = time.perf_counter()
    d.get(url)
    while not d.execute_script(
        "return window.envshade && (window.envshade.marks['first anti-aliased frame'] "
        "|| window.envshade.error)"
    ):
        time.sleep(0.01)
    wall = time.perf_counter() - t
    cpu1 = browser_cpu(profile)
    timeline = d.execute_script(TIMELINE)
    assert "first frame" in timeline["marks"], d.execute_script("return window.envshade.error")
    return {
        "wall": wall,
        "page": timeline["marks"]["first frame"] / 1000,
        "sharp": timeline["marks"]["first anti-aliased frame"] / 1000,
        "frame": d.execute_script("return window.envshade.viewer.frameMs"),
        "gpu": cpu1.get("gpu-process", 0) - cpu0.get("gpu-process", 0),
        "renderer": cpu1.get("renderer", 0) - cpu0.get("renderer", 0),
        "timeline": timeline,
    }


def describe(name: str, loads: list[dict[str, Any]]) -> None:
    """One line per kind of load: ranges over the runs."""

    def rng(key: str, unit: str = "s", scale: float = 1.0) -> str:
        v = sorted(x[key] * scale for x in loads)
        return f"{v[0]:.2f}-{v[-1]:.2f} {unit}" if unit == "s" else f"{v[0]:.0f}-{v[-1]:.0f} ms"

    pages = ", ".join(f"{x['page']:.2f}" for x in loads)
    sharp = ", ".join(f"{x['sharp']:.2f}" for x in loads)
    print(f"envshade view, {name} ({len(loads)} runs): page to first frame {pages} s, to the "
          f"first anti-aliased frame {sharp} s (Selenium: {rng('wall')}); the anti-aliased "
          f"frame {rng('frame', 'ms')}; "
          f"GPU process CPU {rng('gpu')}, renderer CPU {rng('renderer')}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="1024x768")
    ap.add_argument("--detail", type=int, default=40)  # teapot(40): 102,080 triangles
    ap.add_argument("--runs", type=int, default=3, help="page loads in one running browser")
    ap.add_argument("--cold", type=int, default=3, help="first loads of fresh browsers")
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="envshade-bench-"))
    big = tmp / "sunset_2048.hdr"
    subprocess.run(
        [ENVSHADE, "convert", str(SHARED / "sunset.hdr"), str(big), "--to", "latlong"]
        + ["--size", "1024", "-q"],
        check=True,
    )
    opts = ["--env", str(big), "--detail", str(a.detail), "--size", a.size]
    t0 = time.perf_counter()
    server = subprocess.Popen([ENVSHADE, "view", "--no-browser", *opts], stdout=subprocess.PIPE)
    assert server.stdout is not None
    url = server.stdout.readline().decode().strip()
    up = time.perf_counter() - t0
    cold: list[dict[str, Any]] = []
    warm: list[dict[str, Any]] = []
    again: list[float] = []
    try:
        # A fresh browser (new profile: no shader caches) for each cold load, as a user's
        # `envshade view` usually starts one; its first load only.
        for k in range(a.cold):
            profile = str(tmp / f"cold{k}")
            d = chrome(profile)
            try:
                cold.append(page_load(d, url, profile))
            finally:
                d.quit()
        profile = str(tmp / "warm")
        d = chrome(profile)
        try:
            page_load(d, url, profile)  # this browser's first load (a cold one), not counted
            for _ in range(a.runs):
                warm.append(page_load(d, url, profile))
                again.append(
                    d.execute_async_script(
                        "const done = arguments[0], v = window.envshade.viewer;"
                        "v.orbit.rotate(10, 0); v.redraw().then(() => done(v.frameMs));"
                    )
                )
        finally:
            d.quit()
    finally:
        server.terminate()
    renders = []
    for _ in range(a.runs):
        t = time.perf_counter()
        subprocess.run([ENVSHADE, "render", *opts, "-o", str(tmp / "r.png")], check=True,
                       capture_output=True)  # fmt: skip
        renders.append(time.perf_counter() - t)
    for name, loads in (("fresh browser", cold), ("running browser", warm)):
        if loads:
            print(f"best {name} load:")
            print_timeline(min(loads, key=lambda x: x["page"])["timeline"])
    print(f"teapot({a.detail}), 2048x1024 map, {a.size}; load average {os.getloadavg()[0]:.1f}")
    print(f"envshade view: server up (URL printed) {up:.2f} s")
    if cold:
        describe("first load of a fresh browser", cold)
    if warm:
        describe("a running browser", warm)
        print(f"envshade view: a second frame (camera turned) {min(again):.0f} ms")
        best = min(x["page"] for x in warm)
        print(f"envshade render (fresh process): {min(renders):.2f} s; "
              f"viewer (running browser) / render {best / min(renders):.2f}")  # fmt: skip
    shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
