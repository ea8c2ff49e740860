"""Shader parameters: names, kinds, defaults and parsing (from the CLI, TOML or Python).

Every shader has a fixed set of named parameters; an unknown name or an unparsable value is a
user error (EnvshadeError). Colours are linear RGB; ``#rrggbb`` strings are sRGB-decoded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import as_float, as_int
from ..errors import EnvshadeError

__all__ = ["SHADERS", "SHADER_PARAMS", "Param", "resolve_params", "parse_color", "parse_ramp"]

SHADERS = ("mirror", "glass", "diffuse", "sh", "lights", "pbr", "toon")


@dataclass(frozen=True)
class Param:
    """kind: float | int | color | dir | ramp | choice:a/b;  help: one line.

    lo, hi : the closed range of a float or int parameter (None: unbounded on that side).
    """

    kind: str
    default: Any
    help: str = ""
    lo: float | None = None
    hi: float | None = None


_COMMON = {
    "outline": Param("float", 0.0, "inverted-hull outline width in pixels (0: off)", 0, 64),
    "outline_color": Param("color", (0.0, 0.0, 0.0), "outline colour"),
    "edges": Param("float", 0.0, "screen-space edge width in pixels (0: off)", 0, 64),
    "edge_color": Param("color", (0.0, 0.0, 0.0), "screen-space edge colour"),
    "edge_depth": Param("float", 0.05, "relative depth jump that makes an edge", 0, 1e6),
    "edge_normal": Param("float", 0.4, "1 - cos of the normal bend that makes an edge", 0, 2),
    "dynamic": Param(
        "float", 0.0, "mirror/glass, 1: see the other objects via a dynamic cube map", 0, 1
    ),
    "cube_size": Param("int", 256, "face size of the dynamic cube map", 1, 4096),
}

SHADER_PARAMS: dict[str, dict[str, Param]] = {
    "mirror": {
        "tint": Param("color", (1.0, 1.0, 1.0), "colour multiplying the reflection"),
        "fresnel": Param(
            "float", 0.0, "blend of Schlick Fresnel (0: perfect mirror, 1: full)", 0, 1
        ),
        "f0": Param("float", 0.04, "reflectance at normal incidence for the Fresnel term", 0, 1),
    },
    "glass": {
        "ior": Param("float", 1.5, "index of refraction (green channel)", 0.01, 100),
        "dispersion": Param("float", 0.02, "index step per channel: red ior-d, blue ior+d", -1, 1),
        "tint": Param("color", (1.0, 1.0, 1.0), "colour of the refracted light"),
    },
    "diffuse": {"albedo": Param("color", (0.8, 0.8, 0.8), "diffuse reflectance")},
    "sh": {"albedo": Param("color", (0.8, 0.8, 0.8), "diffuse reflectance")},
    "lights": {
        "albedo": Param("color", (0.8, 0.8, 0.8), "diffuse reflectance"),
        "lights": Param("int", 16, "number of median-cut lights (1..256)", 1, 256),
    },
    "pbr": {
        "albedo": Param("color", (0.95, 0.64, 0.54), "base colour"),
        "roughness": Param("float", 0.3, "GGX roughness in [0, 1]", 0, 1),
        "metalness": Param("float", 1.0, "metalness in [0, 1]", 0, 1),
    },
    "toon": {
        "color": Param("color", (0.85, 0.3, 0.15), "base colour of the default diffuse ramp"),
        "diffuse_ramp": Param("ramp", None, "diffuse ramp (default: 3 shades of color)"),
        "specular_ramp": Param("ramp", None, "specular ramp (default: a white highlight)"),
        "edge_ramp": Param("ramp", None, "silhouette ramp over n.v (default: dark below 0.2)"),
        "ramp_filter": Param("choice:nearest/linear", "nearest", "ramp texture filtering"),
        "shininess": Param("float", 40.0, "exponent of n.h for the specular ramp", 0, 1e4),
        "light": Param("dir", "env", "light direction x,y,z or 'env' (brightest direction)"),
    },
}
# The toon shader draws hull outlines by default (screen-space edges on request: edges=1);
# every shader accepts both.
_TOON_DEFAULTS = {"outline": 2.0}
for _name, _spec in SHADER_PARAMS.items():
    for _k, _p in _COMMON.items():
        d = _TOON_DEFAULTS.get(_k, _p.default) if _name == "toon" else _p.default
        _spec[_k] = Param(_p.kind, d, _p.help, _p.lo, _p.hi)

_NAMED = {
    "black": (0.0, 0.0, 0.0),
    "white": (1.0, 1.0, 1.0),
    "grey": (0.5, 0.5, 0.5),
    "gray": (0.5, 0.5, 0.5),
    "red": (1.0, 0.0, 0.0),
    "green": (0.0, 1.0, 0.0),
    "blue": (0.0, 0.0, 1.0),
    "gold": (1.0, 0.71, 0.29),
}


#: Largest colour component (linear radiance scale) and direction component accepted.
MAX_COLOR = 1e6


def parse_color(
    value: Any, what: str = "colour", lo: float = 0.0, hi: float = MAX_COLOR
) -> tuple[float, float, float]:
    """A linear RGB triple from (r, g, b), a grey float, 'r,g,b', '#rgb'/'#rrggbb' or a name.

    Every component must be finite and in [lo, hi] (booleans are not numbers).
    """
    if isinstance(value, str):
        s = value.strip().lower()
        if s in _NAMED:
            return _NAMED[s]
        if s.startswith("#") and len(s) in (4, 7):
            h = s[1:] if len(s) == 7 else "".join(c * 2 for c in s[1:])
            try:
                srgb = np.array([int(h[k : k + 2], 16) for k in (0, 2, 4)]) / 255.0
            except ValueError:
                raise EnvshadeError(f"{what}: bad hex colour {value!r}") from None
            from .._imaging import srgb_decode

            return tuple(float(x) for x in srgb_decode(srgb))  # type: ignore[return-value]
        parts = [p for p in s.replace(" ", ",").split(",") if p]
    elif np.ndim(value) == 0:
        parts = [value]
    else:
        parts = list(np.asarray(value).reshape(-1))
    if any(isinstance(x, bool | np.bool_) for x in parts):
        raise EnvshadeError(f"{what}: true/false is not a colour component, got {value!r}")
    try:
        vals = [float(p) for p in parts]
    except (TypeError, ValueError, OverflowError):
        raise EnvshadeError(f"{what}: cannot read {value!r} as a colour") from None
    if len(vals) == 1:
        vals = vals * 3
    if len(vals) != 3 or not all(np.isfinite(vals)):
        raise EnvshadeError(f"{what}: a colour needs 3 finite numbers, got {value!r}")
    if not all(lo <= x <= hi for x in vals):
        raise EnvshadeError(f"{what}: components must lie in [{lo:g}, {hi:g}], got {value!r}")
    return (vals[0], vals[1], vals[2])


def parse_ramp(value: Any, what: str = "ramp") -> np.ndarray:
    """A (W, 3) ramp from colours, (position, colour) stops, 'c1,c2,..'/'p:c,..', or an image.

    Strings: comma-separated items ``[POS:]COLOUR`` with COLOUR a hex code, a name or a grey
    level; or the path of an image file, whose middle row becomes the ramp.
    """
    from ..shade.toon import ramp

    if isinstance(value, (str, Path)) and Path(str(value)).suffix and Path(str(value)).exists():
        from ..io import read_image

        img = read_image(value)
        return np.ascontiguousarray(img[img.shape[0] // 2], dtype=np.float32)
    if isinstance(value, str):
        items: list[Any] = []
        for tok in [t for t in value.split(",") if t.strip()]:
            if ":" in tok:
                p, c = tok.split(":", 1)
                try:
                    pos = float(p)
                except ValueError:
                    raise EnvshadeError(f"{what}: bad stop position in {tok!r}") from None
                items.append((pos, parse_color(c, what)))
            else:
                items.append(parse_color(tok, what))
        if any(isinstance(i, tuple) and len(i) == 2 for i in items) and not all(
            isinstance(i, tuple) and len(i) == 2 for i in items
        ):
            raise EnvshadeError(f"{what}: give positions for every stop or for none")
        value = items
    try:
        seq = list(value)
        if seq and all(isinstance(s, (tuple, list)) and len(s) == 2 for s in seq):
            seq = [(float(p), np.asarray(parse_color(c, what))) for p, c in seq]
            return ramp(seq)
        return ramp([np.asarray(parse_color(c, what)) for c in seq])
    except (TypeError, ValueError) as exc:
        raise EnvshadeError(f"{what}: cannot read the ramp {value!r} ({exc})") from None


def _opt_int(x: float | None) -> int | None:
    return None if x is None else int(x)


def _convert(shader: str, name: str, p: Param, value: Any) -> Any:
    what = f"shader {shader!r} parameter {name!r}"
    if p.kind == "float" or p.kind == "int":
        if isinstance(value, bool | np.bool_):  # TOML true/false are not numbers
            raise EnvshadeError(f"{what}: expected a number, got {str(value).lower()}")
        try:
            v = float(value)  # numbers, and strings from the command line
        except (TypeError, ValueError):
            raise EnvshadeError(f"{what}: expected a number, got {value!r}") from None
        if p.kind == "int":
            return as_int(what, v, lo=_opt_int(p.lo), hi=_opt_int(p.hi))
        return as_float(what, v, lo=p.lo, hi=p.hi)
    if p.kind == "color":
        return parse_color(value, what)
    if p.kind == "ramp":
        return None if value is None else parse_ramp(value, what)
    if p.kind == "dir":
        if isinstance(value, str) and value.strip().lower() == "env":
            return "env"
        d = np.asarray(parse_color(value, what, -MAX_COLOR, MAX_COLOR), float)
        if np.linalg.norm(d) == 0:
            raise EnvshadeError(f"{what}: the direction must not be zero")
        return tuple(float(x) for x in d / np.linalg.norm(d))
    if p.kind.startswith("choice:"):
        options = p.kind.split(":", 1)[1].split("/")
        s = str(value).strip().lower()
        if s not in options:
            raise EnvshadeError(f"{what}: use one of {', '.join(options)}, got {value!r}")
        return s
    raise AssertionError(p.kind)


def resolve_params(shader: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
    """Defaults of ``shader`` updated with ``params`` (validated and converted)."""
    if shader not in SHADER_PARAMS:
        raise EnvshadeError(f"unknown shader {shader!r}: use one of {', '.join(SHADERS)}")
    spec = SHADER_PARAMS[shader]
    out = {
        k: (_convert(shader, k, p, p.default) if p.default is not None else None)
        for k, p in spec.items()
    }
    for k, v in (params or {}).items():
        if k not in spec:
            raise EnvshadeError(
                f"unknown parameter {k!r} for shader {shader!r}: use one of {', '.join(spec)}"
            )
        out[k] = _convert(shader, k, spec[k], v)
    return out


def parse_param_args(items: list[str]) -> dict[str, str]:
    """``name=value`` strings (the CLI's --param) to a dict; malformed items are user errors."""
    out: dict[str, str] = {}
    for it in items:
        if "=" not in it:
            raise EnvshadeError(f"--param {it!r}: expected name=value")
        k, v = it.split("=", 1)
        if not k.strip():
            raise EnvshadeError(f"--param {it!r}: empty name")
        out[k.strip()] = v.strip()
    return out
