"""An on-disk cache of resampling matrices, so repeated command-line conversions start fast.

Building the anti-aliased, power-balanced matrix for a large pair of shapes takes seconds
(:func:`envshade.envmap.resample_matrix`); applying it takes tens of milliseconds. The
``envshade`` command keeps the big ones (over a million weights) in ``$ENVSHADE_CACHE_DIR``,
else ``$XDG_CACHE_HOME/envshade/resample`` or ``~/.cache/envshade/resample``; set
``ENVSHADE_CACHE=0`` to switch it off. Entries are keyed by the arguments and a hash of the
resampling code, written atomically, and the oldest are removed beyond 2 GiB.
"""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from .atomic import atomic_path

__all__ = ["cache_dir", "disk_cached_matrix"]

MIN_NNZ = 1_000_000
MAX_BYTES = 2 << 30


def cache_dir() -> Path | None:
    """The cache folder, or None when ``ENVSHADE_CACHE=0``."""
    if os.environ.get("ENVSHADE_CACHE", "1").strip().lower() in ("0", "off", "no", "false"):
        return None
    d = os.environ.get("ENVSHADE_CACHE_DIR")
    if d:
        return Path(d)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "envshade" / "resample"


@functools.cache
def _code_hash() -> str:
    import importlib

    from .. import __version__

    h = hashlib.sha256(__version__.encode())
    for name in ("convert", "cube", "latlong", "layouts", "sampling"):
        mod = importlib.import_module(f"envshade.envmap.{name}")
        h.update(Path(str(mod.__file__)).read_bytes())
    return h.hexdigest()[:16]


def _evict(folder: Path) -> None:
    files = sorted(folder.glob("*.npz"), key=lambda p: p.stat().st_mtime, reverse=True)
    total = 0
    for f in files:
        total += f.stat().st_size
        if total > MAX_BYTES:
            f.unlink(missing_ok=True)


def disk_cached_matrix(folder: Path | None = None) -> Callable[..., sp.csr_matrix]:
    """A drop-in for :func:`~envshade.envmap.resample_matrix` that keeps big results on disk."""
    from ..envmap import resample_matrix

    where = folder if folder is not None else cache_dir()

    def get(*args: Any) -> sp.csr_matrix:
        if where is None:
            return resample_matrix(*args)
        key = hashlib.sha256(repr((_code_hash(), args)).encode()).hexdigest()[:32]
        path = where / f"{key}.npz"
        if path.is_file():
            try:
                with np.load(path) as z:
                    m = sp.csr_matrix(
                        (z["data"], z["indices"], z["indptr"]), shape=tuple(z["shape"])
                    )
                os.utime(path)
                return m
            except (OSError, ValueError, KeyError):
                path.unlink(missing_ok=True)
        m = resample_matrix(*args)
        if m.nnz >= MIN_NNZ:
            try:
                where.mkdir(parents=True, exist_ok=True)
                with atomic_path(path) as tmp, open(tmp, "wb") as fh:
                    np.savez(
                        fh, data=m.data, indices=m.indices, indptr=m.indptr, shape=np.array(m.shape)
                    )
                _evict(where)
            except OSError:
                pass  # a cache that cannot be written is only slower
        return m

    return get
