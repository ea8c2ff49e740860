"""Curve fitting speed, side by side with geomdl and splipy (issue 20).

Global cubic interpolation (A9.1, chord-length parameters, averaging knots) of a 3-D random
walk: 300 points against geomdl (pure Python), 100,000 points against splipy's
``curve_factory.interpolate`` (scipy.sparse spsolve) on the same basis and parameters, the
parameters and knots computed by envshade's helpers inside splipy's timed call so that both do
the same work. Least-squares approximation (A9.7) against geomdl too. Every peer's control
points are checked against envshade's. Prints a markdown table (copied into bench/README.md).

    .venv/bin/python bench/fitting.py
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable

import numpy as np
import splipy
from geomdl import fitting as gfit
from splipy import curve_factory

from envshade.geom import fitting
from envshade.geom.nurbs import basis_matrix


def best(fn: Callable[[], object], repeat: int = 5) -> tuple[float, object]:
    out = fn()
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        t.append(time.perf_counter() - t0)
    return min(t), out


def splipy_interpolate(q: np.ndarray) -> np.ndarray:
    u = fitting.parameters(q)
    kn = fitting.averaging_knots(u, 3)
    crv = curve_factory.interpolate(q, splipy.BSplineBasis(order=4, knots=kn), u)
    return np.asarray(crv.controlpoints)


def main() -> None:
    rng = np.random.default_rng(2026)
    rows: list[tuple[str, str, float, str]] = []
    ratios = []

    q = np.cumsum(rng.normal(size=(300, 3)), axis=0)
    t_es, c = best(lambda: fitting.interpolate_curve(q, 3))
    rows.append(("interpolate 300", "envshade interpolate_curve", t_es, "-"))
    t_gd, g = best(lambda: gfit.interpolate_curve(q.tolist(), 3), repeat=1)
    diff = np.abs(np.asarray(g.ctrlpts) - c.control_points).max()  # type: ignore[attr-defined]
    rows.append(("interpolate 300", "geomdl fitting.interpolate_curve", t_gd, f"{diff:.1e}"))
    ratios.append(("interpolate 300 vs geomdl", t_gd / t_es))

    t_ea, a = best(lambda: fitting.approximate_curve(q, 3, 60))
    rows.append(("approximate 300 -> 60", "envshade approximate_curve", t_ea, "-"))
    t_ga, ga = best(lambda: gfit.approximate_curve(q.tolist(), 3, ctrlpts_size=60), repeat=1)
    diff = np.abs(np.asarray(ga.ctrlpts) - a.control_points).max()  # type: ignore[attr-defined]
    rows.append(("approximate 300 -> 60", "geomdl fitting.approximate_curve", t_ga, f"{diff:.1e}"))
    ratios.append(("approximate 300 vs geomdl", t_ga / t_ea))

    big = np.cumsum(rng.normal(size=(100_000, 3)), axis=0)
    t_eb, cb = best(lambda: fitting.interpolate_curve(big, 3))
    rows.append(("interpolate 100,000", "envshade interpolate_curve", t_eb, "-"))
    t_sp, sp = best(lambda: splipy_interpolate(big))
    diff = np.abs(np.asarray(sp) - cb.control_points).max()  # type: ignore[attr-defined]
    rows.append(("interpolate 100,000", "splipy curve_factory.interpolate", t_sp, f"{diff:.1e}"))
    u = fitting.parameters(big)
    for name, cp in (("envshade", cb.control_points), ("splipy", sp)):  # type: ignore[attr-defined]
        at = basis_matrix(3, cb.knots, u, sparse=True) @ cp  # type: ignore[attr-defined]
        print(f"{name}: max |C(u_k) - Q_k| = {np.abs(at - big).max():.1e} (values ~1e2)")
    ratios.append(("interpolate 100,000 vs splipy", t_sp / t_eb))

    s = np.linspace(0.0, 20.0 * np.pi, 100_000)
    spiral = np.stack([np.cos(s) * (1 + 0.1 * s), np.sin(s) * (1 + 0.1 * s), 0.05 * s], -1)
    t_fit, fc = best(lambda: fitting.fit_curve(spiral, 3, tol=1e-4), repeat=1)
    n_fit = fc.n_control  # type: ignore[attr-defined]
    rows.append(("fit_curve spiral 100,000, tol 1e-4", f"envshade ({n_fit} control points)",
                 t_fit, "-"))  # fmt: skip

    print(f"machine: {platform.processor() or platform.machine()}, numpy {np.__version__}")
    print()
    print("| case | implementation | time (s) | max abs diff of control points vs envshade |")
    print("| --- | --- | ---: | ---: |")
    for case, impl, t, d in rows:
        print(f"| {case} | {impl} | {t:.4f} | {d} |")
    print()
    for name, r in ratios:
        print(f"{name}: envshade {r:.1f}x faster")


if __name__ == "__main__":
    main()
