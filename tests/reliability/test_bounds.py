"""Bounded work (issue 13): every size, level, order, detail and sample option is checked
against an estimate of its memory before any work starts, in the library function (so the
API is bounded too); the refusal names the estimate, the budget and a value that fits."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from envshade.envmap import LatLongMap, convert, procedural
from envshade.errors import EnvshadeError
from envshade.geom import teapot, torus, uv_sphere
from envshade.io import save_env, write_mesh
from envshade.light import BakeOptions, brdf_lut, irradiance_map, prefilter_specular, sh_project
from envshade.limits import check_memory, largest_fitting, memory_budget, parse_size
from envshade.render import check_frame
from envshade.subdiv import subdivide

from ._cli import refused

#: The refusal's shape: estimate, budget, and (usually) a value that fits.
NEEDS = r"needs about [0-9.]+ [KMGT]iB, more than the memory budget of 4\.0 GiB"


@pytest.fixture(autouse=True)
def budget(monkeypatch: pytest.MonkeyPatch) -> None:
    """A fixed 4 GiB budget, so that the refusals do not depend on this machine's memory."""
    monkeypatch.setenv("ENVSHADE_MAX_MEMORY", "4G")


@pytest.fixture(scope="module")
def pano(tmp_path_factory: pytest.TempPathFactory) -> Path:
    env = procedural.sky(np.radians(25), 3.0, height=16)
    (p,) = save_env(env, tmp_path_factory.mktemp("bounds") / "sky.exr")
    return p


@pytest.fixture(scope="module")
def quads_1600(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("bounds") / "torus1600.obj"
    write_mesh(p, torus(1.0, 0.35, 40, 40))
    return p


def _fits(line: str, option: str) -> int:
    m = re.search(rf"{re.escape(option)} (\d+) fits", line)
    assert m, line
    return int(m.group(1))


# -- the command line: "Hangs and memory blow-ups" -----------------------------------------
def test_convert_size_20000(tmp_path: Path, pano: Path, capsys) -> None:
    out = tmp_path / "c.hdr"
    line = refused(capsys, "convert", pano, out, "--to", "hcross", "--size", 20000, out=out,
                   match=NEEDS)  # fmt: skip
    assert 1000 < _fits(line, "size") < 20000


def test_render_detail_2000(tmp_path: Path, capsys) -> None:
    out = tmp_path / "r.png"
    line = refused(capsys, "render", "--detail", 2000, "-o", out, "--size", "64x48", out=out,
                   match=r"teapot at detail 2000 .*" + NEEDS)  # fmt: skip
    assert 1 <= _fits(line, "detail") < 2000


def test_render_size_and_msaa(tmp_path: Path, capsys) -> None:
    out = tmp_path / "r.png"
    refused(capsys, "render", "--size", "8192x8192", "--msaa", 64, "-o", out, out=out,
            match=NEEDS + r".*(msaa|frame edge of) \d+ fits")  # fmt: skip


def test_subdivide_levels_8_on_1600_quads(tmp_path: Path, quads_1600: Path, capsys) -> None:
    out = tmp_path / "s.obj"
    line = refused(capsys, "subdivide", quads_1600, "-o", out, "--levels", 8, out=out,
                   match=r"8 catmull-clark levels \(104857600 faces\) " + NEEDS)  # fmt: skip
    assert _fits(line, "levels") == 5  # 1.6 M faces at about 700 bytes each
    refused(capsys, "subdivide", quads_1600, "-o", out, "--levels", 5, "--limit", out=out,
            match=r"levels 4 fits")  # fmt: skip


@pytest.mark.parametrize(
    ("option", "value", "match"),
    [
        ("--sh", 1000, r"--sh must be >= 0 and <= 64, got 1000"),
        ("--irradiance", 100000, NEEDS + r".*--irradiance \d+ fits"),
        ("--lut", 100000, r"--lut must be >= 0 and <= 1024, got 100000"),
        ("--specular", 1 << 16, NEEDS + r".*--specular \d+ fits"),
    ],
)
def test_bake_sizes(
    tmp_path: Path, pano: Path, capsys, option: str, value: int, match: str
) -> None:
    out = tmp_path / "bake"
    refused(capsys, "bake", pano, "-o", out, option, value, out=out, match=match)


# -- the library: the same bounds without the command line ----------------------------------
def test_named_size_fits_and_one_more_does_not(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ENVSHADE_MAX_MEMORY", "16M")
    env = LatLongMap(np.ones((8, 16, 3), np.float32))
    with pytest.raises(EnvshadeError, match="budget of 16.0 MiB") as exc:
        convert(env, "cube", 20000)
    n = _fits(str(exc.value), "size")
    out = convert(env, "cube", n)
    assert out.data.shape == (6, n, n, 3) and np.allclose(out.data, 1.0)
    with pytest.raises(EnvshadeError, match=f"size {n} fits"):
        convert(env, "cube", n + 1)


def test_library_functions_are_bounded() -> None:
    env = LatLongMap(np.ones((8, 16, 3), np.float32))
    with pytest.raises(EnvshadeError, match=NEEDS + r".*size \d+ fits"):
        irradiance_map(env, 100000)
    with pytest.raises(EnvshadeError, match=NEEDS):
        prefilter_specular(env, 1 << 16, 2)
    with pytest.raises(EnvshadeError, match="<= 1024"):
        brdf_lut(100000)
    with pytest.raises(EnvshadeError, match="<= 64"):
        sh_project(env, 1000)
    with pytest.raises(EnvshadeError, match=NEEDS + r".*n \d+ fits"):
        teapot(2000)
    with pytest.raises(EnvshadeError, match=NEEDS):
        uv_sphere(1.0, 20000, 40000)
    with pytest.raises(EnvshadeError, match=NEEDS + r".*levels \d+ fits"):
        subdivide(torus(1.0, 0.35, 40, 40), levels=8)
    with pytest.raises(EnvshadeError, match=NEEDS):
        check_frame((16384, 16384), 64)
    with pytest.raises(EnvshadeError, match=NEEDS + r".*--irradiance \d+ fits"):
        BakeOptions(irradiance=100000).validate(env)


def test_a_level_that_fits_runs() -> None:
    """The bounds refuse only what does not fit: small work still runs, with its result."""
    m = subdivide(torus(1.0, 0.35, 8, 6), levels=3)
    assert m.n_faces == 48 * 4**3
    assert sh_project(LatLongMap(np.ones((8, 16, 3), np.float32)), 64).shape == (65**2, 3)


def test_budget_setting(monkeypatch: pytest.MonkeyPatch) -> None:
    assert memory_budget() == 4 * 2**30
    assert parse_size("512M") == 512 * 2**20 and parse_size("8GiB") == 8 * 2**30
    assert parse_size("1e9") == 10**9
    monkeypatch.setenv("ENVSHADE_MAX_MEMORY", "lots")
    with pytest.raises(EnvshadeError, match="ENVSHADE_MAX_MEMORY='lots' is not a size"):
        check_memory(1.0, "anything")
    monkeypatch.setenv("ENVSHADE_MAX_MEMORY", "1K")
    with pytest.raises(EnvshadeError, match=r"needs about 2\.0 KiB.*; n 32 fits"):
        check_memory(2048, "x", option="n", estimate_of=lambda v: v * v)
    check_memory(1024, "x")  # at the budget: allowed
    with pytest.raises(EnvshadeError, match="needs about"):
        check_memory(float("nan"), "an estimate that overflowed")


@pytest.mark.parametrize("budget_bytes", [0, 1, 99, 100, 1000, 12345])
def test_largest_fitting_is_the_largest(budget_bytes: int) -> None:
    def est(v: int) -> float:
        return 3.0 * v * v + 1

    got = largest_fitting(est, lo=1, hi=10**6, budget=budget_bytes)
    brute = [v for v in range(1, 200) if est(v) <= budget_bytes]
    assert got == (max(brute) if brute else None)
    assert largest_fitting(est, lo=1, hi=5, budget=1e9) == 5  # capped by hi
