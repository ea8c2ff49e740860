"""Every GLSL shader against its NumPy twin on the same G-buffer pixels.

The G-buffer (world positions, normals facing the eye, view directions) is rendered in float
without MSAA; the CPU shades it with envshade.shade and the result must match the GLSL image
within 2e-3 (linear radiance) on every pixel whose 3x3 neighbourhood is covered by the same
object. Environment inputs are smooth analytic functions baked to cubes and filtered
bilinearly on the GPU, so texture filtering error stays far below the tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from envshade import shade
from envshade.envmap import CubeMap
from envshade.render.gl import Renderer, toon_ramps
from envshade.render.params import resolve_params
from envshade.render.scene import transform_matrix
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA, bake, smooth_env

TOL = 2e-3
SIZE = (128, 96)
MODEL = transform_matrix((0.2, -0.1, 0.0), (5.0, -20.0, 3.0), (1.1, 0.95, 1.0))


def irradiance_fn(d: np.ndarray) -> np.ndarray:
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([2.0 + 0.8 * y + 0.3 * x, 1.6 + 0.5 * z + 0.2 * x * y, 1.2 + 0.4 * y * z], -1)


def level_fn(k: int):  # type: ignore[no-untyped-def]
    def f(d: np.ndarray) -> np.ndarray:
        return smooth_env(d) * (1.0 - 0.1 * k) + 0.05 * k * d[..., 1:2]

    return f


def _lut() -> np.ndarray:
    c = (np.arange(16) + 0.5) / 16
    rough, nv = np.meshgrid(c, c, indexing="ij")
    return np.stack([0.5 + 0.4 * nv - 0.3 * rough + 0.1 * nv * rough, 0.05 + 0.1 * rough], -1)


SH = np.array(
    [
        [1.5, 1.2, 1.0],
        [0.3, 0.2, 0.1],
        [-0.1, 0.2, 0.3],
        [0.25, -0.1, 0.05],
        [0.05, 0.02, 0.0],
        [-0.04, 0.03, 0.06],
        [0.1, 0.05, -0.05],
        [0.02, -0.03, 0.04],
        [-0.06, 0.01, 0.02],
    ]
)
LIGHT_DIRS = np.array([[0.3, 0.9, 0.3], [-0.8, 0.2, 0.5], [0.1, -0.6, 0.8], [0.0, 0.0, 1.0]])
LIGHT_DIRS /= np.linalg.norm(LIGHT_DIRS, axis=1, keepdims=True)
LIGHT_INT = np.array([[2.0, 1.8, 1.5], [0.5, 0.7, 1.0], [0.3, 0.2, 0.1], [0.4, 0.4, 0.4]])
LEVELS = 5


@pytest.fixture(scope="module")
def rig(env_smooth: CubeMap, pot):  # type: ignore[no-untyped-def]
    r = Renderer(SIZE, msaa=0, env_mipmaps=False)
    r.set_env_inputs(
        env_smooth,
        irradiance=bake(irradiance_fn, 64),
        sh=SH,
        lights=(LIGHT_DIRS, LIGHT_INT),
        specular=[bake(level_fn(k), 64) for k in range(LEVELS)],
        lut=_lut(),
    )
    gb = r.gbuffer(pot, CAMERA, MODEL)
    yield r, gb
    r.release()


def _interior(gb) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Covered pixels whose 3x3 neighbourhood is covered by the same object (no silhouette)."""
    obj = gb.object
    ok = gb.covered.copy()
    h, w = ok.shape
    pad = np.pad(obj, 1, constant_values=-2)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            ok &= pad[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w] == obj
    return ok


def _twin(shader: str, p: dict, gb, r) -> np.ndarray:  # type: ignore[no-untyped-def]
    n, v = gb.normal.astype(np.float64), gb.view.astype(np.float64)
    if shader == "mirror":
        return shade.mirror(n, v, smooth_env, p["tint"], p["fresnel"], p["f0"])
    if shader == "glass":
        return shade.glass(n, v, smooth_env, p["ior"], p["dispersion"], p["tint"])
    if shader == "diffuse":
        return shade.lambert_irradiance(n, irradiance_fn, p["albedo"])
    if shader == "sh":
        return shade.lambert_sh(n, SH, p["albedo"])
    if shader == "lights":
        return shade.lambert_lights(n, LIGHT_DIRS, LIGHT_INT, p["albedo"])
    if shader == "pbr":
        levels = [level_fn(k) for k in range(LEVELS)]
        return shade.pbr_split_sum(
            n, v, irradiance_fn, levels, _lut(), p["albedo"], p["roughness"], p["metalness"]
        )
    if shader == "toon":
        ramps = toon_ramps(p)
        return shade.toon(
            n,
            v,
            np.asarray(p["light"]),
            ramps["diffuse_ramp"],
            ramps["specular_ramp"],
            ramps["edge_ramp"],
            p["shininess"],
            p["ramp_filter"],
        )
    raise AssertionError(shader)


CASES = [
    ("mirror", {"tint": (0.9, 0.8, 0.7), "fresnel": 0.6, "f0": 0.1}),
    ("glass", {"ior": 1.45, "dispersion": 0.04, "tint": (0.95, 1.0, 0.9)}),
    ("diffuse", {"albedo": (0.7, 0.5, 0.3)}),
    ("sh", {"albedo": (0.6, 0.7, 0.8)}),
    ("lights", {"albedo": (0.8, 0.6, 0.5)}),
    ("pbr", {"albedo": (0.9, 0.6, 0.3), "roughness": 0.45, "metalness": 0.7}),
    ("pbr", {"albedo": (0.2, 0.5, 0.9), "roughness": 0.0, "metalness": 0.0}),
    (
        "toon",
        {
            "diffuse_ramp": "0:#202050,0.5:#a05030,1:#ffd0a0",
            "specular_ramp": "0:#000000,0.8:#000000,1:#ffffff",
            "edge_ramp": "0:#000000,0.4:#ffffff,1:#ffffff",
            "ramp_filter": "linear",
            "light": "0.4,0.8,0.5",
            "shininess": 30,
            "outline": 0,
            "edges": 0,
        },
    ),
]


@requires_gl
@pytest.mark.parametrize(
    ("shader", "params"), CASES, ids=[f"{s}-{k}" for k, (s, _) in enumerate(CASES)]
)
def test_glsl_matches_numpy_twin(rig, env_smooth, pot, shader, params) -> None:  # type: ignore[no-untyped-def]
    r, gb = rig
    p = resolve_params(shader, params)
    img = r.render(
        pot, env_smooth, CAMERA, shader=shader, model=MODEL, background=False, params=params
    )
    want = _twin(shader, p, gb, r)
    mask = _interior(gb)
    assert mask.sum() > 3000
    err = np.abs(img[mask] - want[mask]).max()
    print(f"twin {shader}: max |GLSL - NumPy| = {err:.2e} over {int(mask.sum())} pixels")
    assert err < TOL, f"{shader}: max |GLSL - NumPy| = {err:.2e}"


@requires_gl
def test_toon_nearest_ramps_match_twin_off_band_edges(rig, env_smooth, pot) -> None:  # type: ignore[no-untyped-def]
    """Nearest ramps: exact agreement except where a ramp coordinate sits on a band edge."""
    r, gb = rig
    params = {"light": "0.3,0.9,0.4", "outline": 0, "edges": 0}
    p = resolve_params("toon", params)
    img = r.render(
        pot, env_smooth, CAMERA, shader="toon", model=MODEL, background=False, params=params
    )
    want = _twin("toon", p, gb, r)
    n = gb.normal.astype(np.float64)
    light = np.asarray(p["light"])
    ramps = toon_ramps(p)
    x = np.clip(n @ light, 0, 1) * len(ramps["diffuse_ramp"])
    v = np.clip(np.sum(n * gb.view, -1), 0, 1) * len(ramps["edge_ramp"])
    h = light + gb.view
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    s = np.maximum(np.sum(n * h, -1), 0) ** p["shininess"] * len(ramps["specular_ramp"])
    near_edge = np.zeros_like(gb.covered)
    for q, tex in ((x, "diffuse_ramp"), (v, "edge_ramp"), (s, "specular_ramp")):
        k = np.round(q)
        inner = (k > 0) & (k < len(ramps[tex]))  # a boundary between two texels
        near_edge |= inner & (np.abs(q - k) < 1e-3)
    mask = _interior(gb) & ~near_edge
    err = np.abs(img[mask] - want[mask]).max()
    assert err < TOL
    assert (~near_edge & _interior(gb)).sum() > 0.98 * _interior(gb).sum()


@requires_gl
def test_screen_space_edges_match_twin(rig, env_smooth, pot) -> None:  # type: ignore[no-untyped-def]
    """Edge coverage (alpha) of the GL pass against the twin run on a G-buffer of twice the
    size (the pre-pass resolution): the same fine edge pixels, averaged 2 x 2."""
    from envshade.render.gl.passes import EDGE_SUPERSAMPLE as SS

    r, _ = rig
    params = {
        "diffuse_ramp": "#ffffff",
        "specular_ramp": "#000000",
        "edge_ramp": "#ffffff",
        "outline": 0,
        "edges": 1,
        "edge_color": "red",
        "light": "0,1,0",
    }
    img = r.render(pot, env_smooth, CAMERA, "toon", MODEL, (1.0, 1.0, 1.0), params=params)
    gpu = 1.0 - img[..., 1]  # red over white: green = 1 - coverage
    fine = Renderer((SIZE[0] * SS, SIZE[1] * SS), msaa=0)
    try:
        gb = fine.gbuffer(pot, CAMERA, MODEL)
    finally:
        fine.release()
    p = resolve_params("toon", params)
    hit = shade.screen_edges(
        gb.normal, gb.depth, gb.covered, gb.position, SS, p["edge_depth"], p["edge_normal"]
    )
    cpu = shade.edge_coverage(hit, SS)
    assert (cpu > 0).sum() > 200
    assert ((cpu > 0) & (cpu < 1)).sum() > 50  # coverage, not a hard threshold
    diff = np.abs(gpu - cpu)
    assert diff.mean() < 2e-3 and (diff > 0.3).mean() < 2e-3, f"{int((diff > 0.3).sum())} px"
