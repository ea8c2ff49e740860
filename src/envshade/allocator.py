"""glibc's malloc thresholds, set once at import to the values glibc itself adopts later.

glibc serves a block over M_MMAP_THRESHOLD (128 KiB at start) with its own mmap and gives it
back to the kernel on free, and trims the heap's top beyond M_TRIM_THRESHOLD (128 KiB). It
raises both on its own (up to 32 MiB and 64 MiB) only once such a block has been freed. Until
then every temporary of a few hundred kilobytes to a few megabytes -- the chunks in which the
plans of :mod:`envshade.envmap` are built -- arrives as fresh pages that the kernel must fault
in and zero, again for every chunk (on the project's machine about 0.5 ms per MB; the numbers
are in bench/README.md). Setting the two thresholds to the values glibc would reach anyway
keeps those temporaries in the heap, where they are reused.

Nothing is changed where the user set either threshold (``MALLOC_MMAP_THRESHOLD_``,
``MALLOC_TRIM_THRESHOLD_``; Dask's nanny sets the latter for its workers), where
``ENVSHADE_MALLOC=default``, or where the C library is not glibc.
"""

from __future__ import annotations

import ctypes
import os
import sys

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "tune_malloc"]

#: glibc's largest dynamic thresholds on 64-bit machines (bytes).
MMAP_THRESHOLD = 32 << 20
TRIM_THRESHOLD = 2 * MMAP_THRESHOLD
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # (malloc.h)
_USER_VARS = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_TOP_PAD_")


def tune_malloc() -> bool:
    """Set the thresholds (see the module docstring); True where they were set."""
    user = os.environ.get("ENVSHADE_MALLOC", "") == "default" or any(
        v in os.environ for v in _USER_VARS
    )
    if user or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
        libc.gnu_get_libc_version  # noqa: B018  (glibc only)
    except (OSError, AttributeError):  # (musl and others)
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) and
                mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))  # fmt: skip
