"""``toon``: the course's ramp shader c = e (d + s), with hull outlines by default."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import toon
from .base import Binder, Param, Shader, TwinInputs

__all__ = ["Toon", "toon_ramps"]


def toon_ramps(p: dict[str, Any]) -> dict[str, NDArray[np.float32]]:
    """The three toon ramps of resolved parameters ``p`` (defaults filled in from ``color``)."""
    c = np.asarray(p["color"], np.float32)
    diffuse = p["diffuse_ramp"]
    if diffuse is None:
        diffuse = np.stack([0.25 * c, 0.6 * c, c]).astype(np.float32)
    spec = p["specular_ramp"]
    if spec is None:
        spec = np.zeros((8, 3), np.float32)
        spec[-1] = 0.9
    edge = p["edge_ramp"]
    if edge is None:
        edge = np.ones((5, 3), np.float32)
        edge[0] = 0.05
    return {"diffuse_ramp": diffuse, "specular_ramp": spec, "edge_ramp": edge}


class Toon(Shader):
    """Ramps are W x 1 textures; the light is a direction or the environment's brightest
    (turned with the environment). Its colours come from the ramps: env_intensity does not
    scale them."""

    name = "toon"
    program = "toon"
    summary = "ramp-based cel shading with hull outlines"
    params = {
        "color": Param("color", (0.85, 0.3, 0.15), "base colour of the default diffuse ramp"),
        "diffuse_ramp": Param("ramp", None, "diffuse ramp (default: 3 shades of color)"),
        "specular_ramp": Param("ramp", None, "specular ramp (default: a white highlight)"),
        "edge_ramp": Param("ramp", None, "silhouette ramp over n.v (default: dark below 0.2)"),
        "ramp_filter": Param("choice:nearest/linear", "nearest", "ramp texture filtering"),
        "shininess": Param("float", 40.0, "exponent of n.h for the specular ramp", 0.0),
        "light": Param("dir", "env", "light direction x,y,z or 'env' (brightest direction)"),
    }
    common_defaults = {"outline": 2.0}

    def light(self, p: dict[str, Any], brightest: Any) -> NDArray[np.float64]:
        """The world light direction: the parameter, else ``brightest`` (world)."""
        return np.asarray(brightest if p["light"] == "env" else p["light"], np.float64)

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        ramps = toon_ramps(p)
        for name in ("diffuse_ramp", "specular_ramp", "edge_ramp"):
            b.texture(f"u_{name}", b.ramp(ramps[name], p["ramp_filter"]))
        light = self.light(p, b.brightest() if p["light"] == "env" else None)
        b.vec3("u_light_dir", light)
        b.set("u_shininess", float(p["shininess"]))

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        ramps = toon_ramps(p)
        return toon(
            t.normal,
            t.view,
            self.light(p, t.brightest),
            ramps["diffuse_ramp"],
            ramps["specular_ramp"],
            ramps["edge_ramp"],
            p["shininess"],
            p["ramp_filter"],
        )
