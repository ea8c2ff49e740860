"""``diffuse``: Lambert from the irradiance cube map (the lecture's second environment map)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import lambert_irradiance
from .base import Binder, Param, Shader, TwinInputs


class Diffuse(Shader):
    name = "diffuse"
    program = "diffuse"
    summary = "Lambert from an irradiance cube map, one lookup by the normal"
    params = {"albedo": Param("color", (0.8, 0.8, 0.8), "diffuse reflectance")}

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        b.texture("u_irradiance", b.irradiance())
        b.vec3("u_albedo", p["albedo"])

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        return t.intensity * lambert_irradiance(t.to_env(t.normal), t.irradiance, p["albedo"])
