"""NURBS evaluation speed, side by side with geomdl, splipy and scipy (issue 5).

Surface: degree 3 x 3, 20 x 20 control points, random weights in [0.5, 2], on a 500 x 500
grid. Curve: degree 3, 50 control points, at 10^6 random parameters (polynomial: scipy's
BSpline is polynomial; a rational run is listed too). geomdl is timed on fewer points (it runs
~20k points/s) and reported in points per second. Every peer's output is checked against
envshade's. Prints a markdown table (copied into bench/README.md).

    .venv/bin/python bench/nurbs.py
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable

import numpy as np
import splipy
from geomdl import NURBS, BSpline
from scipy.interpolate import BSpline as ScipyBSpline

from envshade.geom.nurbs import NurbsCurve, NurbsSurface


def best(fn: Callable[[], object], repeat: int = 5) -> tuple[float, object]:
    out = fn()
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t.append(time.perf_counter() - t0)
    return min(t), out


def knots(rng: np.random.Generator, p: int, n: int) -> np.ndarray:
    return np.r_[np.zeros(p + 1), np.sort(rng.uniform(0, 1, n - p - 1)), np.ones(p + 1)]


def main() -> None:
    rng = np.random.default_rng(2026)
    rows: list[tuple[str, str, float, int, str]] = []

    # ---------------- surface ----------------
    p = q = 3
    n = 20
    ku, kv = knots(rng, p, n), knots(rng, q, n)
    cp = rng.normal(size=(n, n, 3))
    w = rng.uniform(0.5, 2.0, (n, n))
    srf = NurbsSurface(p, q, ku, kv, cp, w)
    g = np.linspace(0.0, 1.0, 500)
    t_es, ref = best(lambda: srf.evaluate_grid(g, g))
    ref = np.asarray(ref)
    rows.append(("surface 500x500", "envshade evaluate_grid", t_es, g.size**2, "-"))

    bu = splipy.BSplineBasis(order=p + 1, knots=ku)
    bv = splipy.BSplineBasis(order=q + 1, knots=kv)
    hom = np.concatenate([cp * w[..., None], w[..., None]], -1)
    # splipy stores rational points projectively (w x, w y, w z, w), u index fastest
    sp_srf = splipy.Surface(bu, bv, hom.transpose(1, 0, 2).reshape(-1, 4), rational=True)
    t_sp, out = best(lambda: sp_srf(g, g))
    diff = np.abs(np.asarray(out) - ref).max()
    rows.append(("surface 500x500", "splipy Surface", t_sp, g.size**2, f"{diff:.1e}"))

    gs = NURBS.Surface(normalize_kv=False)
    gs.degree_u, gs.degree_v = p, q
    gs.ctrlpts_size_u, gs.ctrlpts_size_v = n, n
    gs.ctrlpts = cp.reshape(-1, 3).tolist()
    gs.weights = w.ravel().tolist()
    gs.knotvector_u, gs.knotvector_v = ku.tolist(), kv.tolist()
    gg = np.linspace(0.0, 1.0, 60)
    uv = [[float(a), float(b)] for a in gg for b in gg]
    t_gd, out = best(lambda: gs.evaluate_list(uv), repeat=1)
    diff = np.abs(np.asarray(out) - srf.evaluate_grid(gg, gg).reshape(-1, 3)).max()
    rows.append(("surface 500x500", "geomdl evaluate_list (60x60)", t_gd, len(uv), f"{diff:.1e}"))

    # ---------------- curve ----------------
    m = 50
    kc = knots(rng, 3, m)
    pc = rng.normal(size=(m, 3))
    u = rng.uniform(0.0, 1.0, 1_000_000)
    crv = NurbsCurve(3, kc, pc)
    t_ec, cref = best(lambda: crv.evaluate(u))
    cref = np.asarray(cref)
    rows.append(("curve 10^6", "envshade evaluate", t_ec, u.size, "-"))
    rc = NurbsCurve(3, kc, pc, rng.uniform(0.5, 2.0, m))
    t_er, _ = best(lambda: rc.evaluate(u))
    rows.append(("curve 10^6", "envshade evaluate (rational)", t_er, u.size, "-"))

    sb = ScipyBSpline(kc, pc, 3, extrapolate=False)
    t_sc, out = best(lambda: sb(u))
    diff = np.abs(np.asarray(out) - cref).max()
    rows.append(("curve 10^6", "scipy BSpline", t_sc, u.size, f"{diff:.1e}"))

    spc = splipy.Curve(splipy.BSplineBasis(order=4, knots=kc), pc)
    t_spc, out = best(lambda: spc(u), repeat=2)
    diff = np.abs(np.asarray(out) - cref).max()
    rows.append(("curve 10^6", "splipy Curve", t_spc, u.size, f"{diff:.1e}"))

    gc = BSpline.Curve(normalize_kv=False)
    gc.degree = 3
    gc.ctrlpts = pc.tolist()
    gc.knotvector = kc.tolist()
    us = u[:20_000].tolist()
    t_gc, out = best(lambda: gc.evaluate_list(us), repeat=1)
    diff = np.abs(np.asarray(out) - cref[:20_000]).max()
    rows.append(("curve 10^6", "geomdl evaluate_list (2e4 pts)", t_gc, len(us), f"{diff:.1e}"))

    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print()
    print("| case | implementation | time (s) | points | M points/s | max abs diff vs envshade |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for case, impl, t, npts, d in rows:
        print(f"| {case} | {impl} | {t:.4f} | {npts} | {npts / t / 1e6:.3f} | {d} |")
    print()
    es = g.size**2 / t_es
    print(f"surface: envshade / splipy = {t_sp / t_es:.2f}x faster; "
          f"envshade / geomdl = {es / (len(uv) / t_gd):.0f}x")  # fmt: skip
    print(f"curve: envshade / scipy = {t_sc / t_ec:.2f}x faster; "
          f"envshade / splipy = {t_spc / t_ec:.2f}x; envshade / geomdl = "
          f"{(u.size / t_ec) / (len(us) / t_gc):.0f}x")  # fmt: skip

    # ---------------- tessellation (no peer: reported for reference) ----------------
    from envshade.geom.nurbs_shapes import teapot_nurbs
    from envshade.geom.tessellate import tessellate_surfaces

    print()
    print("| teapot tessellation | vertices | triangles | chordal error | time (s) |")
    print("| --- | ---: | ---: | ---: | ---: |")
    pats = teapot_nurbs()
    for tol in (1e-2, 3e-3, 1e-3):
        t0 = time.perf_counter()
        res = tessellate_surfaces(pats, tol)
        dt = time.perf_counter() - t0
        m = res.mesh
        print(
            f"| tol {tol:g} | {m.n_vertices} | {m.n_faces} | {res.chordal_error:.3g} | {dt:.2f} |"
        )


if __name__ == "__main__":
    main()
