"""Small helpers shared by the shading twins."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: A radiance lookup: unit directions (..., 3) -> radiance (..., 3).
Lookup = Callable[[NDArray[np.float64]], NDArray[Any]]


def normalize(v: ArrayLike) -> NDArray[np.float64]:
    """Unit vectors along the last axis (zero vectors stay zero), like GLSL normalize()."""
    a = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.divide(a, n, out=np.zeros_like(a), where=n > 0)


def dot(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Dot product along the last axis, (...)."""
    return np.sum(np.asarray(a, np.float64) * np.asarray(b, np.float64), axis=-1)


def as_lookup(env: Any) -> Lookup:
    """An EnvMap (its bilinear ``sample``) or a callable, as a direction -> radiance function."""
    if callable(env):
        return env  # type: ignore[no-any-return]
    sample = getattr(env, "sample", None)
    if sample is None:
        raise TypeError("env must be an EnvMap or a callable dirs (..., 3) -> radiance (..., 3)")
    return lambda d: np.asarray(sample(d), np.float64)[..., :3]
