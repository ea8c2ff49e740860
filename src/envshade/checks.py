"""Argument checks shared by every public function: one clear error per wrong value.

Each check names the argument and what it expected, and raises
:class:`~envshade.errors.EnvshadeError` (a ``ValueError``) for a wrong value and ``TypeError``
for a wrong type. Floats are never truncated to integers, booleans are not numbers, complex
arrays are not real, and NaN/Inf are refused with their count and first location.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import DTypeLike, NDArray

from .errors import EnvshadeError
from .threads import run_parts, split


def _range_text(lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    return " and ".join(parts)


def _in_range(v: float, lo: float | None, hi: float | None, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (v <= lo if lo_open else v < lo):
        return False
    return not (hi is not None and (v >= hi if hi_open else v > hi))


def as_int(name: str, value: Any, *, lo: int | None = None, hi: int | None = None) -> int:
    """A whole number in ``[lo, hi]``: an int, a NumPy integer or an integral float (2.0).

    ``2.7``, ``True``, ``"3"`` and NaN are refused (never truncated).
    """
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a whole number, not {type(value).__name__}")
    if isinstance(value, numbers.Integral):
        iv = int(value)
    else:
        fv = float(value)
        if not (math.isfinite(fv) and fv.is_integer()):
            raise EnvshadeError(f"{name} must be a whole number, got {fv:g}")
        iv = int(fv)
    if not _in_range(iv, lo, hi, False, False):
        raise EnvshadeError(f"{name} must be {_range_text(lo, hi, False, False)}, got {iv}")
    return iv


def as_float(
    name: str,
    value: Any,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """A finite real number in the given range (``lo_open``: strictly above ``lo``)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, not {type(value).__name__}")
    fv = float(value)
    if not math.isfinite(fv):
        raise EnvshadeError(f"{name} must be a finite number, got {fv}")
    if not _in_range(fv, lo, hi, lo_open, hi_open):
        raise EnvshadeError(f"{name} must be {_range_text(lo, hi, lo_open, hi_open)}, got {fv:g}")
    return fv


def nonfinite_message(name: str, arr: NDArray[Any]) -> str | None:
    """'3 non-finite values in NAME (first at index (2, 0))', or None when all are finite.

    A finite sum answers the common all-finite case in one pass, without a full-size boolean
    mask (NaN and infinities propagate; a sum that overflows is checked texel by texel)."""
    arr = np.asarray(arr)
    if arr.size and np.issubdtype(arr.dtype, np.floating):
        flat = arr.reshape(-1) if arr.flags.c_contiguous else arr
        parts = split(len(flat)) if flat.ndim == 1 and flat.size >= 1 << 20 else [slice(None)]

        def total(part: slice) -> Any:
            with np.errstate(over="ignore", invalid="ignore"):  # (per thread)
                return flat[part].sum()

        if np.isfinite(np.array(run_parts(total, parts), np.float64)).all():
            return None
    bad = ~np.isfinite(arr)
    count = int(np.count_nonzero(bad))
    if not count:
        return None
    first = tuple(int(i) for i in np.unravel_index(int(np.argmax(bad)), arr.shape))
    return f"{count} non-finite value{'s' if count > 1 else ''} in {name} (first at index {first})"


def as_array(
    name: str,
    value: Any,
    *,
    shape: Sequence[int | None] | None = None,
    dtype: DTypeLike = np.float64,
    finite: bool = True,
    min_len: int = 0,
) -> NDArray[Any]:
    """``value`` as a new real array of ``dtype``, checked.

    Parameters
    ----------
    shape : sequence of int or None, optional
        Expected shape; ``None`` entries match any length (``(None, 3)`` is n points in 3-D).
    finite : bool
        Refuse NaN/Inf, naming their count and first index.
    min_len : int
        Least length of the first axis.
    """
    if isinstance(value, str | bytes) or value is None:
        raise TypeError(f"{name} must be an array of numbers, not {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError) as exc:  # ragged lists
        raise TypeError(f"{name} must be a rectangular array of numbers ({exc})") from None
    kind = arr.dtype.kind
    if kind == "c":
        raise TypeError(f"{name} must be real, not complex")
    if kind not in "biuf" or (kind == "b" and np.dtype(dtype).kind != "b"):
        raise TypeError(f"{name} must be an array of numbers, not of {arr.dtype}")
    target = np.dtype(dtype)
    if target.kind in "iu" and kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise EnvshadeError(f"{name} must hold whole numbers (indices), got fractions")
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == d for s, d in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise EnvshadeError(f"{name} must have shape {want}, got {arr.shape}")
    if arr.ndim and arr.shape[0] < min_len:
        raise EnvshadeError(f"{name} needs at least {min_len} entries, got {arr.shape[0]}")
    out = np.array(arr, dtype=target)
    if finite and target.kind == "f":
        msg = nonfinite_message(name, out)
        if msg:
            raise EnvshadeError(msg)
    return out


def as_instance(name: str, value: Any, cls: type, hint: str = "") -> Any:
    """``value`` itself when it is a ``cls``; else a TypeError naming what was expected.

    hint : how to get one ("load one with envshade.load_env(path)"), appended to the message.
    """
    if not isinstance(value, cls):
        extra = f"; {hint}" if hint else ""
        article = "an" if cls.__name__[:1] in "AEIOU" else "a"
        got = type(value).__name__
        raise TypeError(f"{name} must be {article} {cls.__name__}, not {got}{extra}")
    return value


def as_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """One of the strings ``choices`` (a TypeError for a non-string)."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be one of {', '.join(choices)}, not {type(value).__name__}")
    if value not in choices:
        raise EnvshadeError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


#: Attribute set on a checked environment map (its data is read-only, so it stays true).
_FINITE_FLAG = "_envshade_finite"


def finite_map(name: str, env: Any) -> Any:
    """Refuse an environment map with NaN/Inf texels (count and first index); ``env`` back.

    The answer is remembered on the map (its data is read-only), so a map is scanned once.
    """
    if getattr(env, _FINITE_FLAG, False):
        return env
    data = env.data
    msg = nonfinite_message(f"{name} data", data)
    if msg:
        raise EnvshadeError(f"{msg}; replace them first (load_env(..., nonfinite='zero'))")
    mark_finite(env)
    return env


def mark_finite(env: Any) -> None:
    """Record that ``env``'s data is known to be finite (a loader that checked it)."""
    try:
        object.__setattr__(env, _FINITE_FLAG, True)
    except AttributeError:  # a type with __slots__: checked again next time
        pass
