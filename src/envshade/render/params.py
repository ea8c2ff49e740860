"""Parsing of parameter values (from the CLI, TOML or Python): colours, ramps, rotations.

Each shader's parameter schema lives with the shader (:mod:`envshade.render.shaders`);
``SHADERS``, ``SHADER_PARAMS`` and ``resolve_params`` are re-exported here. An unparsable
value is a user error (EnvshadeError). Colours are linear RGB; ``#rrggbb`` is sRGB-decoded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..checks import nonfinite_message
from ..errors import EnvshadeError

__all__ = [
    "parse_color",
    "parse_param_args",
    "parse_ramp",
    "parse_env_rotation",
    "parse_env_intensity",
]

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
        row = np.ascontiguousarray(img[img.shape[0] // 2], dtype=np.float32)
        bad = nonfinite_message(f"the middle row (row {img.shape[0] // 2}) of {value}", row)
        if bad:
            raise EnvshadeError(f"{what}: {bad}; a ramp needs finite colours")
        return row
    if isinstance(value, str):
        items: list[Any] = []
        for tok in [t for t in value.split(",") if t.strip()]:
            if ":" in tok:
                p, c = tok.split(":", 1)
                try:
                    pos = float(p)
                except ValueError:
                    raise EnvshadeError(f"{what}: bad stop position in {tok!r}") from None
                if not 0.0 <= pos <= 1.0:
                    raise EnvshadeError(f"{what}: stop positions lie in [0, 1], got {tok!r}")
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


def parse_env_rotation(value: Any, what: str = "env_rotate") -> NDArray[np.float64] | None:
    """A 3x3 environment rotation from YAW,PITCH,ROLL degrees ('y,p,r', a sequence) or a matrix.

    The convention of ``convert --rotate`` (:func:`envshade.envmap.rotation_matrix`,
    R = R_y(yaw) R_x(pitch) R_z(roll)): radiance from direction d moves to R d. None gives
    None (not given). Non-finite or malformed values are user errors.
    """
    from ..envmap import rotation_matrix

    if value is None:
        return None
    if isinstance(value, str):
        parts: Any = [p for p in value.replace(" ", ",").split(",") if p]
    else:
        parts = value
    try:
        a = np.asarray(parts, dtype=np.float64)
    except (TypeError, ValueError):
        raise EnvshadeError(f"{what} {value!r}: expected YAW,PITCH,ROLL in degrees") from None
    if a.shape == (3, 3):
        if not np.all(np.isfinite(a)) or not np.allclose(a @ a.T, np.eye(3), atol=1e-6):
            raise EnvshadeError(f"{what}: a rotation matrix must be finite and orthonormal")
        return a
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise EnvshadeError(
            f"{what} {value!r}: expected YAW,PITCH,ROLL as 3 finite numbers of degrees"
        )
    return rotation_matrix(*np.radians(a))


def parse_env_intensity(value: Any, what: str = "env_intensity") -> float:
    """A finite, non-negative multiplier of the environment's radiance."""
    if isinstance(value, bool):
        raise EnvshadeError(f"{what}: expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise EnvshadeError(f"{what}: expected a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0:
        raise EnvshadeError(f"{what}: expected a finite number >= 0, got {value!r}")
    return v


def __getattr__(name: str) -> Any:
    """SHADERS, SHADER_PARAMS, resolve_params and Param, from the shader registry."""
    if name in ("SHADERS", "SHADER_PARAMS", "resolve_params", "Param"):
        from . import shaders

        return getattr(shaders, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
