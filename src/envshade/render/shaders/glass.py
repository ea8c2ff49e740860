"""``glass``: refraction with dispersion and Fresnel, through one or two interfaces.

Total internal reflection (ior < 1: a bubble of air in water) falls back to the reflected
ray. ``interfaces = 2`` follows the ray out through the back surface (Wyman 2005), from a
pre-pass of the object's back faces.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import EnvshadeError
from ...shade import glass, glass_two_interface
from .base import Binder, Param, Shader, TwinInputs


class Glass(Shader):
    name = "glass"
    program = "glass"
    summary = "refraction with dispersion and Fresnel, one or two interfaces"
    params = {
        "ior": Param("float", 1.5, "index of refraction (green channel)", 0.0, 10.0, True),
        "dispersion": Param("float", 0.02, "index step per channel: red ior-d, blue ior+d", 0.0),
        "tint": Param("color", (1.0, 1.0, 1.0), "colour of the refracted light"),
        "interfaces": Param("int", 1, "1: front surface only; 2: out through the back too", 1, 2),
    }

    def check(self, p: dict[str, Any]) -> None:
        if p["ior"] - p["dispersion"] <= 0:
            raise EnvshadeError(
                f"shader 'glass': ior - dispersion must be positive, got "
                f"{p['ior']:g} - {p['dispersion']:g}"
            )

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        b.texture("u_env", b.env_cube())
        b.vec3("u_tint", p["tint"])
        b.set("u_ior", float(p["ior"]))
        b.set("u_dispersion", float(p["dispersion"]))
        b.set("u_interfaces", int(p["interfaces"]))
        if p["interfaces"] == 2:
            pos, nrm = b.backfaces()
            b.texture("u_back_pos", pos)
            b.texture("u_back_normal", nrm)

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        args = (p["ior"], p["dispersion"], p["tint"])
        if p["interfaces"] == 1:
            n, v = t.to_env(t.normal), t.to_env(t.view)
            return t.intensity * glass(n, v, t.env, *args)

        def look(d: NDArray[np.float64]) -> NDArray[np.float64]:  # world -> the env's frame
            return np.asarray(t.env(t.to_env(d)), np.float64)

        out = glass_two_interface(
            t.position,
            t.normal,
            t.view,
            t.pixels,
            t.back_position,
            t.back_normal,
            t.back_covered,
            t.view_proj,
            look,
            *args,
        )
        return t.intensity * out

    def needs_backfaces(self, p: dict[str, Any]) -> bool:
        return bool(p["interfaces"] == 2)

    def uses_dynamic_cube(self, p: dict[str, Any]) -> bool:
        return True
