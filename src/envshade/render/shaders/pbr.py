"""``pbr``: image-based GGX with the split sum (Karis 2013)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import pbr_split_sum
from .base import Binder, Param, Shader, TwinInputs


class PBR(Shader):
    name = "pbr"
    program = "pbr"
    summary = "GGX metal/dielectric from prefiltered cubes and the split-sum table"
    params = {
        "albedo": Param("color", (0.95, 0.64, 0.54), "base colour"),
        "roughness": Param("float", 0.3, "GGX roughness", 0.0, 1.0),
        "metalness": Param("float", 1.0, "metalness", 0.0, 1.0),
    }

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        spec = b.specular()
        lod = float(p["roughness"]) * (len(spec) - 1)
        l0 = int(np.floor(lod))
        l1 = min(l0 + 1, len(spec) - 1)
        b.texture("u_irradiance", b.irradiance())
        b.texture("u_spec0", spec[l0])
        b.texture("u_spec1", spec[l1])
        b.texture("u_lut", b.lut())
        b.set("u_spec_mix", lod - l0)
        b.vec3("u_albedo", p["albedo"])
        b.set("u_roughness", float(p["roughness"]))
        b.set("u_metalness", float(p["metalness"]))

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        n, v = t.to_env(t.normal), t.to_env(t.view)
        out = pbr_split_sum(
            n, v, t.irradiance, t.specular, t.lut, p["albedo"], p["roughness"], p["metalness"]
        )
        return t.intensity * out
