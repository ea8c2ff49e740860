"""Shader bindings as data: what each shader's ``bind`` sets, recorded for the browser.

:class:`RecordingBinder` has the methods a shader's binding calls on the renderer (uniform
values, textures by name, the environment's inputs) but records them as JSON-able operations
instead of calling GL; the page replays them on its own program (``renderer.js``), so it
needs no per-shader code. Textures are handles the page resolves: ``env:cube``,
``env:irradiance``, ``env:specular:K``, ``lut`` and ``ramp:K`` (tables sent along).
:func:`bind_ops` drives it with each shader's own ``bind`` where the render package has a
shader registry, else with the binding of :meth:`envshade.render.gl.Renderer._bind_material`
(one function per shader below, in the order and with the names the renderer uses).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...envmap import EnvMap
from ...errors import EnvshadeError
from .. import ibl

__all__ = ["RecordingBinder", "bind_ops"]

MAX_LIGHTS = 256


def _plain(v: Any) -> Any:
    a = np.asarray(v, np.float64)
    return float(a) if a.ndim == 0 else a.reshape(-1).tolist()


class RecordingBinder:
    """Records one object's binding for environment ``env`` (see the module docstring)."""

    def __init__(self, env: EnvMap) -> None:
        self.env = env
        self.ops: list[dict[str, Any]] = []
        self.ramps: list[dict[str, Any]] = []
        self.needs: set[str] = set()

    def set(self, name: str, value: Any) -> None:
        self.ops.append({"op": "set", "name": name, "value": _plain(value)})

    def vec3(self, name: str, value: Any) -> None:
        self.set(name, np.asarray(value, np.float64).reshape(3))

    def array(self, name: str, values: Any) -> None:
        self.set(name, values)

    def texture(self, name: str, tex: str) -> None:
        self.ops.append({"op": "texture", "name": name, "tex": tex})

    def env_cube(self) -> str:
        return "env:cube"

    def irradiance(self) -> str:
        self.needs.add("irradiance")
        return "env:irradiance"

    def specular(self) -> list[str]:
        self.needs.add("specular")
        return [f"env:specular:{k}" for k in range(len(ibl.specular_levels(self.env)))]

    def lut(self) -> str:
        self.needs.add("specular")
        return "lut"

    def sh(self) -> NDArray[np.float64]:
        return np.asarray(ibl.sh9_irradiance(self.env), np.float64)

    def lights(self, count: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return ibl.directional_lights(self.env, int(count))

    def light_block(self, name: str, dirs: Any, colours: Any) -> int:
        d = np.asarray(dirs, np.float64).reshape(-1, 3)[:MAX_LIGHTS]
        c = np.asarray(colours, np.float64).reshape(-1, 3)[:MAX_LIGHTS]
        self.ops.append({"op": "block", "name": name, "dirs": d.tolist(), "colors": c.tolist()})
        return len(d)

    def ramp(self, table: Any, filter: str) -> str:
        rows = np.asarray(table, np.float64).reshape(-1, 3)
        self.ramps.append({"rows": rows.tolist(), "filter": filter})
        return f"ramp:{len(self.ramps) - 1}"

    def brightest(self) -> NDArray[np.float64]:
        return np.asarray(ibl.brightest_direction(self.env), np.float64)

    def time(self) -> float:
        return 0.0

    def backfaces(self) -> Any:
        raise EnvshadeError("the browser viewer has no back-face pass")


# -- the renderer's bindings, shader by shader ----------------------------------------------
def _mirror(b: RecordingBinder, p: dict[str, Any]) -> None:
    b.texture("u_env", b.env_cube())
    b.vec3("u_tint", p["tint"])
    b.set("u_fresnel", float(p["fresnel"]))
    b.set("u_f0", float(p["f0"]))


def _glass(b: RecordingBinder, p: dict[str, Any]) -> None:
    b.texture("u_env", b.env_cube())
    b.vec3("u_tint", p["tint"])
    b.set("u_ior", float(p["ior"]))
    b.set("u_dispersion", float(p["dispersion"]))


def _diffuse(b: RecordingBinder, p: dict[str, Any]) -> None:
    b.texture("u_irradiance", b.irradiance())
    b.vec3("u_albedo", p["albedo"])


def _sh(b: RecordingBinder, p: dict[str, Any]) -> None:
    b.array("u_sh", b.sh())
    b.vec3("u_albedo", p["albedo"])


def _lights(b: RecordingBinder, p: dict[str, Any]) -> None:
    n = b.light_block("Lights", *b.lights(int(p["lights"])))
    b.set("u_n_lights", n)
    b.vec3("u_albedo", p["albedo"])


def _pbr(b: RecordingBinder, p: dict[str, Any]) -> None:
    spec = b.specular()
    lod = float(p["roughness"]) * (len(spec) - 1)
    l0 = int(np.floor(lod))
    b.texture("u_irradiance", b.irradiance())
    b.texture("u_spec0", spec[l0])
    b.texture("u_spec1", spec[min(l0 + 1, len(spec) - 1)])
    b.set("u_spec_mix", lod - l0)
    b.texture("u_lut", b.lut())
    b.vec3("u_albedo", p["albedo"])
    b.set("u_roughness", float(p["roughness"]))
    b.set("u_metalness", float(p["metalness"]))


def _toon(b: RecordingBinder, p: dict[str, Any]) -> None:
    from ..gl import toon_ramps

    ramps = toon_ramps(p)
    for name in ("diffuse_ramp", "specular_ramp", "edge_ramp"):
        b.texture(f"u_{name}", b.ramp(ramps[name], p["ramp_filter"]))
    b.vec3("u_light_dir", b.brightest() if p["light"] == "env" else p["light"])
    b.set("u_shininess", float(p["shininess"]))


_BIND = {
    "mirror": _mirror,
    "glass": _glass,
    "diffuse": _diffuse,
    "sh": _sh,
    "lights": _lights,
    "pbr": _pbr,
    "toon": _toon,
}


def _binding(shader: str) -> Any:
    """The shader's own ``bind`` where the render package has a shader registry
    (``envshade.render.shaders.get_shader``, one home per shader), else the table above."""
    import importlib

    try:
        registry = importlib.import_module("envshade.render.shaders")
    except ImportError:
        return _BIND[shader]
    get = getattr(registry, "get_shader", None)
    return get(shader).bind if get is not None else _BIND[shader]


def bind_ops(shader: str, p: dict[str, Any], env: EnvMap) -> dict[str, Any]:
    """The recorded binding of ``shader`` with resolved parameters ``p`` under ``env``.

    Returns {"ops": [...], "ramps": [{"rows", "filter"}], "needs": [environment inputs],
    "world_dirs": [uniforms holding world directions given as parameters]} (the page turns
    those with the world when it turns the environment).
    """
    b = RecordingBinder(env)
    _binding(shader)(b, p)
    world = ["u_light_dir"] if shader == "toon" and p["light"] != "env" else []
    return {"ops": b.ops, "ramps": b.ramps, "needs": sorted(b.needs), "world_dirs": world}
