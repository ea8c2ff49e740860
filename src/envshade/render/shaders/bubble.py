"""``bubble``: a soap film with thin-film interference colours (the lecture's bubble demo).

Fresnel reflection of a film of ``thickness`` nm (plus a swirling field of amplitude
``swirl`` nm that a turntable animates through the frame time) over the straight-through
view; see :mod:`envshade.shade.film`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...shade import bubble
from .base import Binder, Param, Shader, TwinInputs


class Bubble(Shader):
    name = "bubble"
    program = "bubble"
    summary = "soap film: thin-film interference over a straight-through view"
    params = {
        "thickness": Param("float", 400.0, "mean film thickness in nm", 0.0, 1e5, True),
        "film_ior": Param("float", 1.33, "index of refraction of the film", 1.0, 3.0),
        "swirl": Param("float", 150.0, "amplitude in nm of the swirling thickness field", 0.0),
        "swirl_scale": Param("float", 3.0, "spatial frequency of the swirls (per unit)", 0.0),
    }

    def bind(self, b: Binder, p: dict[str, Any]) -> None:
        b.texture("u_env", b.env_cube())
        b.set("u_thickness", float(p["thickness"]))
        b.set("u_film_ior", float(p["film_ior"]))
        b.set("u_swirl", float(p["swirl"]))
        b.set("u_swirl_scale", float(p["swirl_scale"]))
        b.set("u_time", float(b.time()))

    def twin(self, t: TwinInputs, p: dict[str, Any]) -> NDArray[np.float64]:
        out = bubble(
            t.position,
            t.normal,
            t.view,
            t.env,
            p["thickness"],
            p["film_ior"],
            p["swirl"],
            p["swirl_scale"],
            t.time,
            t.rotation,
        )
        return t.intensity * out

    def uses_dynamic_cube(self, p: dict[str, Any]) -> bool:
        return True
