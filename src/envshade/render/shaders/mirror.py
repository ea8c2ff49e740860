"""``mirror``: reflection mapping per pixel, with tint and an optional Schlick Fresnel."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import mirror
from .base import Binder, Param, Shader, TwinInputs


class Mirror(Shader):
    name = "mirror"
    program = "mirror"
    summary = "perfect or Fresnel-weighted reflection of the environment"
    params = {
        "tint": Param("color", (1.0, 1.0, 1.0), "colour multiplying the reflection"),
        "fresnel": Param(
            "float", 0.0, "blend of Schlick Fresnel (0: perfect mirror, 1: full)", 0.0, 1.0
        ),
        "f0": Param("float", 0.04, "reflectance at normal incidence for the Fresnel term", 0, 1),
    }

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        b.texture("u_env", b.env_cube())
        b.vec3("u_tint", p["tint"])
        b.set("u_fresnel", float(p["fresnel"]))
        b.set("u_f0", float(p["f0"]))

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        n, v = t.to_env(t.normal), t.to_env(t.view)
        return t.intensity * mirror(n, v, t.env, p["tint"], p["fresnel"], p["f0"])

    def uses_dynamic_cube(self, p: dict[str, Any]) -> bool:
        return True
