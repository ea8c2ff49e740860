"""``envshade fit``: points CSV -> curve JSON; bad input -> one line, exit 2, nothing written."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envshade.geom.fitting import parameters
from envshade.io.surface_json import read_surfaces


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "envshade.cli", *args], capture_output=True, text=True, check=False
    )


def helix(n: int) -> np.ndarray:
    t = np.linspace(0, 4 * np.pi, n)
    return np.stack([np.cos(t), np.sin(t), 0.2 * t], -1)


def test_fit_interpolates_and_meets_tolerance(tmp_path: Path) -> None:
    pts = helix(200)
    src = tmp_path / "pts.csv"
    src.write_text("x,y,z\n" + "\n".join(",".join(repr(float(v)) for v in p) for p in pts) + "\n")
    out = tmp_path / "curve.json"
    r = run("fit", str(src), "-o", str(out), "--degree", "3")
    assert r.returncode == 0, r.stderr
    (c,) = read_surfaces(out).curves
    assert c.degree == 3 and c.n_control == 200
    np.testing.assert_allclose(c.evaluate(parameters(pts)), pts, atol=1e-12)
    r = run("fit", str(src), "-o", str(out), "--tol", "1e-3")
    assert r.returncode == 0, r.stderr
    (c,) = read_surfaces(out).curves
    assert c.n_control < 60
    assert np.linalg.norm(c.evaluate(parameters(pts)) - pts, axis=1).max() <= 1e-3
    assert float(re.search(r"max error at the points (\S+)", r.stdout).group(1)) <= 1e-3


@pytest.mark.parametrize(
    "text,args,msg",
    [
        ("0,0\n1,1\n2,0\n", (), "needs at least 4 points"),
        ("0,0\n1,1\n1,1\n2,0\n3,3\n", (), "repeated consecutive"),
        ("0,0\n1,nan\n2,0\n3,3\n", (), "non-finite"),
        ("0,0\n1,1\n2,0\n3,3\n", ("--tol", "0"), "tol must be > 0"),
        ("0,0\n1,1,1\n", (), "line 2"),
    ],
)
def test_bad_input(tmp_path: Path, text: str, args: tuple[str, ...], msg: str) -> None:
    src = tmp_path / "pts.csv"
    src.write_text(text)
    out = tmp_path / "curve.json"
    r = run("fit", str(src), "-o", str(out), *args)
    assert r.returncode == 2
    assert msg in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("envshade: error: ")
    assert not out.exists() and list(tmp_path.iterdir()) == [src]
