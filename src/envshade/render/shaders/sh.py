"""``sh``: Lambert from 9 SH irradiance coefficients (Ramamoorthi & Hanrahan 2001), >= 0."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import lambert_sh
from .base import Binder, Param, Shader, TwinInputs


class SH(Shader):
    name = "sh"
    program = "sh"
    summary = "Lambert from 9 spherical-harmonic coefficients (clamped at 0)"
    params = {"albedo": Param("color", (0.8, 0.8, 0.8), "diffuse reflectance")}

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        b.array("u_sh", b.sh())
        b.vec3("u_albedo", p["albedo"])

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        return t.intensity * lambert_sh(t.to_env(t.normal), t.sh, p["albedo"])
