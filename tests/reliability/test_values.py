"""Values (issue 13): numeric options finite and in range, floats never truncated to whole
numbers, NaN/Inf (and negative radiance) refused with a count and a location, and ``check``
giving a genus only for closed manifold components."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from envshade.envmap import LatLongMap, convert
from envshade.errors import EnvshadeError
from envshade.geom import Mesh, NurbsCurve, analyze, torus, uv_sphere
from envshade.io import read_image, write_image, write_mesh
from envshade.render import Camera, resolve_params
from envshade.subdiv import subdivide

from ._cli import refused, run

SMALL = ("--size", "32x24")


# -- render options: the tracebacks and silent wrong results ------------------------
@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("--msaa", "3"), r"msaa must be one of 0, 1, 2, 4, 8, 16, 32, 64, got 3"),
        (("--exposure", "1e9"), r"--exposure must be >= -64 and <= 64, got 1e\+09"),
        (("--exposure", "inf"), r"--exposure must be a finite number, got inf"),
        (("--exposure", "nan"), r"--exposure must be a finite number, got nan"),
        (("--detail", "0"), r"--detail must be >= 1, got 0"),
        (("--camera", "nan,0"), r"--camera 'nan,0': every number must be finite"),
        (("--camera", "10,95"), r"camera elevation must be >= -90 and <= 90, got 95"),
        (("--camera", "0,10,0"), r"camera distance must be > 0"),
        (("--target", "nan,0,0"), r"--target 'nan,0,0': every number must be finite"),
        (("--fov", "inf"), r"--fov must be a finite number"),
        (("--param", "cube_size=2.5"), r"'cube_size' must be a whole number, got 2.5"),
        (("--param", "cube_size=0"), r"'cube_size' must be >= 1 and <= 4096, got 0"),
        (("--shader", "glass", "--param", "ior=0"), r"'ior'.* got '?0"),
        (("--param", "dynamic=inf"), r"'dynamic' must be a finite number"),
    ],
)
def test_render_option_values(tmp_path: Path, capsys, args: tuple[str, ...], match: str) -> None:
    out = tmp_path / "r.png"
    refused(capsys, "render", *args, *SMALL, "-o", out, out=out, match=match)


@pytest.mark.parametrize(
    ("fps", "match"),
    [("nan", r"--fps must be a finite number, got nan"), ("1e-9", r"--fps must be >= 0.1")],
)
def test_turntable_fps(tmp_path: Path, capsys, fps: str, match: str) -> None:
    out = tmp_path / "t.gif"
    refused(capsys, "render", "--fps", fps, "--turntable", 2, *SMALL, "-o", out, out=out,
            match=match)  # fmt: skip


def test_nan_in_a_ramp_image(tmp_path: Path, capsys) -> None:
    img = np.full((5, 16, 3), 0.5, np.float32)
    img[2, 7, 1] = np.nan  # the middle row, which becomes the ramp
    write_image(tmp_path / "ramp.exr", img)
    out = tmp_path / "r.png"
    ramp = f"diffuse_ramp={tmp_path / 'ramp.exr'}"
    refused(capsys, "render", "--shader", "toon", "--param", ramp, *SMALL, "-o", out, out=out,
            match=r"1 non-finite value in the middle row \(row 2\) .*index \(7, 1\)")  # fmt: skip


@pytest.mark.parametrize("command", ["render", "check", "subdivide"])
def test_nan_in_an_obj_vertex(tmp_path: Path, capsys, command: str) -> None:
    src = tmp_path / "nan.obj"
    src.write_text("v 0 0 0\nv 1 0 nan\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    out = tmp_path / ("o.png" if command == "render" else "o.obj")
    args = {
        "render": ("render", "--model", src, *SMALL, "-o", out),
        "check": ("check", src),
        "subdivide": ("subdivide", src, "-o", out),
    }[command]
    refused(capsys, *args, out=out, match=r"nan.obj:2: 1 non-finite value .*line 2")


def test_numbers_are_not_truncated_in_the_library() -> None:
    env = LatLongMap(np.ones((8, 16, 3), np.float32))
    with pytest.raises(EnvshadeError, match="size must be a whole number, got 2.7"):
        convert(env, "cube", 2.7)
    with pytest.raises(TypeError, match="size must be a whole number, not bool"):
        convert(env, "cube", True)
    assert convert(env, "cube", 4.0).size == 4  # an integral float is a whole number
    with pytest.raises(EnvshadeError, match="degree must be a whole number, got 1.5"):
        NurbsCurve(1.5, [0, 0, 1, 1], [[0, 0], [1, 0]])
    with pytest.raises(EnvshadeError, match="mesh faces must hold whole numbers"):
        Mesh(np.eye(3), [[0, 1.5, 2]])
    with pytest.raises(EnvshadeError, match="mesh faces must hold whole numbers"):
        Mesh(np.eye(3), np.array([[0.0, 1.0, 2.5]]))
    with pytest.raises(TypeError, match="mesh vertices must be real, not complex"):
        Mesh(np.eye(3) + 1j, [[0, 1, 2]])
    with pytest.raises(EnvshadeError, match="levels must be a whole number, got 1.5"):
        subdivide(torus(1.0, 0.35, 8, 6), levels=1.5)
    with pytest.raises(EnvshadeError, match="must be a whole number"):
        resolve_params("mirror", {"cube_size": 100.5})
    with pytest.raises(EnvshadeError, match="expected a number, got true"):
        resolve_params("mirror", {"dynamic": True})
    with pytest.raises(EnvshadeError, match="camera eye"):
        Camera(eye=(0.0, float("nan"), 5.0))


# -- NaN, Inf and negative texels in an input image -----------------------------------------
@pytest.fixture
def bad_pano(tmp_path: Path) -> Path:
    img = np.full((16, 32, 3), 0.25, np.float32)
    img[3, 5] = (np.nan, 1.0, 1.0)
    img[9, 20, 2] = np.inf
    img[12, 1, 0] = -0.5
    p = tmp_path / "bad.exr"
    write_image(p, img)
    return p


def test_nonfinite_texels_refused_then_repaired(tmp_path: Path, bad_pano: Path, capsys) -> None:
    out = tmp_path / "o.exr"
    nan = r"2 non-finite texels \(NaN or Inf; first at row 3, column 5\).*--nonfinite zero"
    refused(capsys, "convert", bad_pano, out, "--to", "latlong", out=out, match=nan)
    refused(capsys, "convert", bad_pano, out, "--to", "latlong", "--nonfinite", "zero", out=out,
            match=r"1 negative texels \(first at row 12, column 1\).*--negative zero")  # fmt: skip
    refused(capsys, "info", bad_pano, match=r"2 non-finite texels")
    code, _, err = run(capsys, "convert", bad_pano, out, "--to", "latlong",
                       "--nonfinite", "zero", "--negative", "zero")  # fmt: skip
    assert code == 0, err
    assert "replaced 2 non-finite texels with 0" in err and "replaced 1 negative" in err
    data = read_image(out)  # same layout and size: the repaired texels, untouched
    assert np.all(np.isfinite(data)) and data.min() >= 0.0
    assert data[3, 5].max() == 0.0 and data[12, 1].max() == 0.0 and data[9, 20].max() == 0.0
    assert np.count_nonzero(data == 0.25) == data.size - 9  # every other texel kept
    refused(capsys, "convert", bad_pano, out, "--to", "latlong", "--nonfinite", "maybe",
            match=r"nonfinite must be one of error, zero, got 'maybe'")  # fmt: skip


def test_bake_refuses_a_nan_map(tmp_path: Path, bad_pano: Path, capsys) -> None:
    out = tmp_path / "bake"
    refused(capsys, "bake", bad_pano, "-o", out, out=out, match=r"2 non-finite texels")


# -- check: genus only for closed manifold components ---------------------------------------
def _check_json(capsys, tmp_path: Path, mesh: Mesh) -> dict:
    p = tmp_path / "m.obj"
    write_mesh(p, mesh)
    code, out, err = run(capsys, "check", p, "--json")
    assert code == 0, err
    return json.loads(out)


def test_open_bowtie_is_open_without_a_genus(tmp_path: Path, capsys) -> None:
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [2, 0, 0]], float)
    bowtie = Mesh(v, [[0, 1, 2], [1, 4, 3]])  # two triangles touching at vertex 1
    d = _check_json(capsys, tmp_path, bowtie)
    assert d["genus"] is None and d["nonmanifold_vertices"] == [1]
    assert [c["closed"] for c in d["components"]] == [False, False]
    assert [c["genus"] for c in d["components"]] == [None, None]
    assert [c["boundary_loops"] for c in d["components"]] == [1, 1]
    assert len(d["boundary_loops"]) == 2 and {b["n_edges"] for b in d["boundary_loops"]} == {3}
    p = tmp_path / "m.obj"
    code, text, _ = run(capsys, "check", p)
    assert code == 0 and "genus 0.5" not in text and ", closed" not in text
    assert "non-manifold vertices: 1 (1)" in text


def test_closed_manifold_components_keep_their_genus(tmp_path: Path, capsys) -> None:
    ring, ball = torus(1.0, 0.3, 12, 8), uv_sphere(1.0, 6, 12)
    both = Mesh(np.concatenate([ring.vertices, ball.vertices + [5.0, 0, 0]]),
                list(ring.faces) + [f + ring.n_vertices for f in ball.faces])  # fmt: skip
    r = analyze(both, intersections=False)
    assert sorted(c.genus for c in r.components) == [0, 1] and r.genus == 1
    assert all(c.closed and c.manifold for c in r.components)


def test_closed_but_non_manifold_has_no_genus() -> None:
    # two closed tetrahedra sharing one edge: one component, no boundary, 4 faces at the edge
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1]], float)
    tet = [[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]]
    tet2 = [[0, 4, 1], [0, 5, 4], [0, 1, 5], [1, 4, 5]]
    r = analyze(Mesh(v, tet + tet2), intersections=False)
    assert len(r.components) == 1 and r.nonmanifold_edges == [[0, 1]]
    c = r.components[0]
    assert c.closed and not c.manifold and c.genus is None and r.genus is None
