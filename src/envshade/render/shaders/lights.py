"""``lights``: Lambert under median-cut directional lights (Debevec 2005), up to 256."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import lambert_lights
from .base import Binder, Param, Shader, TwinInputs


class Lights(Shader):
    name = "lights"
    program = "lights"
    summary = "Lambert under k median-cut directional lights"
    params = {
        "albedo": Param("color", (0.8, 0.8, 0.8), "diffuse reflectance"),
        "lights": Param("int", 16, "number of median-cut lights", 1, 256),
    }

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        d, i = b.lights(int(p["lights"]))
        b.set("u_n_lights", b.light_block("Lights", d, i))
        b.vec3("u_albedo", p["albedo"])

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        d, i = t.lights
        return t.intensity * lambert_lights(t.to_env(t.normal), d, i, p["albedo"])
