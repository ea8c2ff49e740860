"""API (issue 13): wrong types and shapes raise EnvshadeError (a ValueError) or TypeError
naming the argument and what it expected; no AttributeError or IndexError escapes a public
function; complex arrays are not cast to real; NaN maps are refused, not turned into NaN."""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import envshade
from envshade.envmap import CubeMap, LatLongMap, convert, make_env
from envshade.errors import EnvshadeError
from envshade.geom import (
    Mesh,
    analyze,
    bezier_curve,
    bezier_patch_grid,
    teapot,
    tessellate_patches,
    uv_sphere,
)
from envshade.io import save_env
from envshade.light import (
    BakeOptions,
    bake,
    brdf_lut,
    direct_irradiance,
    irradiance_at,
    irradiance_map,
    median_cut,
    prefilter_specular,
    sh_basis,
    sh_eval,
    sh_irradiance,
    sh_project,
    sh_rotate,
    sh_window,
    shade_lights,
)
from envshade.subdiv import build_stencils, limit, subdivide
from tests.conftest import requires_gl

ENV = LatLongMap(np.ones((8, 16, 3), np.float32))
MESH = uv_sphere(1.0, 4, 8)
BAD = [np.ones((4, 3)), "abc", None, 3, 2.5, True, [1, 2], {"a": 1}, np.ones((2, 2), complex)]


def test_the_issue_examples_name_the_argument() -> None:
    arr = np.ones((8, 16, 3), np.float32)
    with pytest.raises(TypeError, match=r"env must be an EnvMap, not ndarray; wrap an array"):
        convert(arr, "cube", 4)
    with pytest.raises(TypeError, match=r"env must be an EnvMap, not ndarray"):
        irradiance_map(arr)
    with pytest.raises(TypeError, match=r"mesh must be a Mesh, not ndarray; build one with"):
        subdivide(np.ones((4, 3)))
    with pytest.raises(TypeError, match="data must be an array of real numbers, not complex"):
        LatLongMap(arr + 1j)


CALLS: dict[str, Callable[[Any], Any]] = {
    "convert(env)": lambda b: convert(b, "cube", 4),
    "convert(size)": lambda b: convert(ENV, "cube", b),
    "convert(layout)": lambda b: convert(ENV, b, 4),
    "convert(rotation)": lambda b: convert(ENV, "cube", 4, rotation=b),
    "irradiance_map(env)": lambda b: irradiance_map(b),
    "irradiance_map(size)": lambda b: irradiance_map(ENV, b),
    "irradiance_map(method)": lambda b: irradiance_map(ENV, 4, b),
    "irradiance_map(layout)": lambda b: irradiance_map(ENV, 4, "fast", b),
    "irradiance_at(normals)": lambda b: irradiance_at(ENV, b),
    "direct_irradiance(normal)": lambda b: direct_irradiance(ENV, b),
    "sh_project(env)": lambda b: sh_project(b),
    "sh_project(order)": lambda b: sh_project(ENV, b),
    "sh_project(window)": lambda b: sh_project(ENV, 2, b),
    "sh_basis(dirs)": lambda b: sh_basis(b, 2),
    "sh_basis(order)": lambda b: sh_basis(np.ones((2, 3)), b),
    "sh_eval(coeffs)": lambda b: sh_eval(b, np.ones((2, 3))),
    "sh_eval(dirs)": lambda b: sh_eval(np.ones(9), b),
    "sh_irradiance(coeffs)": lambda b: sh_irradiance(b, np.ones((2, 3))),
    "sh_rotate(R)": lambda b: sh_rotate(np.ones(9), b),
    "sh_rotate(coeffs)": lambda b: sh_rotate(b, np.eye(3)),
    "sh_window(coeffs)": lambda b: sh_window(b),
    "prefilter_specular(env)": lambda b: prefilter_specular(b, 4, 2),
    "prefilter_specular(size)": lambda b: prefilter_specular(ENV, b, 2),
    "prefilter_specular(mips)": lambda b: prefilter_specular(ENV, 4, b),
    "brdf_lut(size)": lambda b: brdf_lut(b, 16),
    "brdf_lut(samples)": lambda b: brdf_lut(8, b),
    "median_cut(env)": lambda b: median_cut(b, 4),
    "median_cut(n)": lambda b: median_cut(ENV, b),
    "shade_lights(normals)": lambda b: shade_lights(b, np.ones(3), median_cut(ENV, 2)),
    "shade_lights(lights)": lambda b: shade_lights(np.ones((2, 3)), np.ones(3), b),
    "bake(env)": lambda b: bake(b, BakeOptions(specular=4, lut=4, irradiance=4)),
    "bake(options)": lambda b: bake(ENV, b),
    "BakeOptions": lambda b: BakeOptions(sh_order=b).validate(),
    "LatLongMap": lambda b: LatLongMap(b),
    "CubeMap": lambda b: CubeMap(b),
    "make_env(layout)": lambda b: make_env(np.ones((8, 16, 3)), b),
    "save_env(env)": lambda b: save_env(b, "unused.hdr"),
    "Mesh(vertices)": lambda b: Mesh(b, [[0, 1, 2]]),
    "Mesh(faces)": lambda b: Mesh(np.ones((3, 3)), b),
    "Mesh(normals)": lambda b: Mesh(np.ones((3, 3)), [[0, 1, 2]], normals=b),
    "analyze": lambda b: analyze(b),
    "subdivide(mesh)": lambda b: subdivide(b),
    "subdivide(scheme)": lambda b: subdivide(MESH, b),
    "subdivide(levels)": lambda b: subdivide(MESH, "loop", b),
    "subdivide(creases)": lambda b: subdivide(MESH, "loop", 1, b),
    "subdivide(corners)": lambda b: subdivide(MESH, "loop", 1, None, b),
    "build_stencils(mesh)": lambda b: build_stencils(b),
    "limit(mesh)": lambda b: limit(b),
    "teapot(n)": lambda b: teapot(b),
    "uv_sphere(radius)": lambda b: uv_sphere(b),
    "tessellate_patches(patches)": lambda b: tessellate_patches(b, 2),
    "bezier_curve(control)": lambda b: bezier_curve(b, np.linspace(0, 1, 3)),
    "bezier_patch_grid(control)": lambda b: bezier_patch_grid(b, [0.5], [0.5]),
    "render(size)": lambda b: envshade.render(MESH, size=b),
    "render(msaa)": lambda b: envshade.render(MESH, size=(8, 8), msaa=b),
    "render(camera)": lambda b: envshade.render(MESH, size=(8, 8), camera=b),
    "render(exposure)": lambda b: envshade.render(MESH, size=(8, 8), exposure=b),
    "render(scene)": lambda b: envshade.render(b, size=(8, 8)),
    "render(shader)": lambda b: envshade.render(MESH, size=(8, 8), shader=b),
    "render(params)": lambda b: envshade.render(MESH, size=(8, 8), params=b),
}


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=requires_gl) if n.startswith("render(") else n for n in CALLS],
)
def test_wrong_arguments_raise_named_errors(name: str) -> None:
    """Each bad value either works (it was a valid argument) or raises EnvshadeError or
    TypeError; never AttributeError, IndexError, a plain numpy ValueError or a ComplexWarning."""
    fn = CALLS[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # ComplexWarning: complex silently cast to real
        for bad in BAD:
            try:
                fn(bad)
            except (EnvshadeError, TypeError):
                continue
            except Exception as exc:  # pragma: no cover - the failure this test exists for
                pytest.fail(f"{name} with {bad!r}: {type(exc).__name__}: {exc}")


def _nan_map() -> LatLongMap:
    d = np.ones((8, 16, 3), np.float32)
    d[2, 5, 1] = np.nan
    d[6, 9, 0] = np.inf
    return LatLongMap(d)


@pytest.mark.parametrize(
    "fn",
    [
        lambda e: convert(e, "cube", 4),
        lambda e: irradiance_map(e, 4),
        lambda e: irradiance_at(e, [0.0, 1.0, 0.0]),
        lambda e: sh_project(e, 2),
        lambda e: prefilter_specular(e, 4, 2),
        lambda e: median_cut(e, 2),
        lambda e: bake(e, BakeOptions(specular=4, lut=4, irradiance=4)),
    ],
    ids=[
        "convert",
        "irradiance_map",
        "irradiance_at",
        "sh_project",
        "prefilter",
        "median_cut",
        "bake",
    ],  # fmt: skip
)
def test_nan_maps_are_refused(fn: Callable[[Any], Any]) -> None:
    with pytest.raises(EnvshadeError, match=r"2 non-finite values in env data \(first at index "
                       r"\(2, 5, 1\)\)"):  # fmt: skip
        fn(_nan_map())


def test_finite_maps_are_scanned_once_and_still_work() -> None:
    env = LatLongMap(np.ones((8, 16, 3), np.float32))
    e = irradiance_map(env, 4)
    assert getattr(env, "_envshade_finite", False)  # remembered: the next call skips the scan
    np.testing.assert_allclose(e.data, 1.0, rtol=1e-5)  # white furnace: E / pi = L
    np.testing.assert_allclose(convert(env, "cube", 4).data, 1.0, rtol=1e-6)


@pytest.mark.parametrize("ext", [".obj", ".ply"])
def test_writing_something_that_is_not_a_mesh_is_a_type_error(tmp_path, ext: str) -> None:  # type: ignore[no-untyped-def]
    from envshade.io import write_mesh

    out = tmp_path / f"m{ext}"
    with pytest.raises(TypeError, match="mesh must be an envshade.geom.Mesh, not ndarray"):
        write_mesh(out, np.zeros((3, 3)))
    assert not out.exists() and not list(tmp_path.iterdir())
