"""Environment-map files: load a panorama (or the embedded default) as an EnvMap."""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path

import numpy as np

from ..envmap import EnvMap, LatLongMap
from ..errors import EnvshadeError
from .images import read_image

__all__ = ["load_env", "default_env_path"]


def default_env_path() -> Path:
    """Path of the embedded default environment (Poly Haven studio, CC0, 1024 x 512)."""
    return Path(str(resources.files("envshade.data").joinpath("studio.hdr")))


@functools.lru_cache(maxsize=1)
def _default_env() -> LatLongMap:
    return LatLongMap(read_image(default_env_path()))


def load_env(
    path: str | os.PathLike[str] | None = None,
    layout: str = "auto",
    fix_nonfinite: bool = False,
) -> EnvMap:
    """Load an environment map; with no path, the embedded ``studio.hdr``.

    Supported here: lat-long panoramas (2:1). Non-finite texels are an error naming how many
    and the first one, unless ``fix_nonfinite`` replaces them with 0.
    """
    if path is None:
        return _default_env()
    p = Path(path)
    img = read_image(p)
    h, w = img.shape[:2]
    if layout == "auto":
        if w != 2 * h:
            raise EnvshadeError(
                f"{p}: cannot detect the layout of a {w}x{h} image (lat-long needs 2:1); "
                "pass layout="
            )
        layout = "latlong"
    if layout != "latlong":
        raise EnvshadeError(f"{p}: unknown environment layout {layout!r}")
    bad = ~np.isfinite(img)
    if bad.any():
        rows, cols = np.nonzero(bad.any(axis=-1))
        if not fix_nonfinite:
            raise EnvshadeError(
                f"{p}: {int(bad.any(axis=-1).sum())} non-finite texels "
                f"(first at row {rows[0]}, column {cols[0]}); pass fix_nonfinite=True to zero them"
            )
        img = np.where(bad, 0.0, img).astype(np.float32)
    return LatLongMap(img)
