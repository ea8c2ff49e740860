"""glibc's malloc thresholds (envshade.allocator): set at import unless the user set their
own, and then temporaries of growing sizes are served from the heap, not as fresh pages."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from envshade.allocator import tune_malloc

# Twenty temporaries of 1-2.2 MB, each larger than the last (as the chunks of a plan build
# grow): glibc's default mmaps every one afresh (about 31 MB of page faults); in the heap
# they reuse the same pages (about 2 MB).
PROBE = """
import resource, sys
import numpy as np
if sys.argv[1] == "envshade":
    import envshade  # noqa: F401
start = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for k in range(20):
    block = np.ones((1 << 18) + k * (1 << 14), np.float32)
    del block
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - start) * 4096 / 2**20)
"""


def _faulted_mb(what: str, **env: str) -> float:
    clean = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_")}
    clean.pop("ENVSHADE_MALLOC", None)
    res = subprocess.run([sys.executable, "-c", PROBE, what], env={**clean, **env},
                         capture_output=True, text=True, check=True)  # fmt: skip
    return float(res.stdout)


def _glibc() -> bool:
    import ctypes

    return sys.platform.startswith("linux") and hasattr(ctypes.CDLL(None), "gnu_get_libc_version")


def test_import_keeps_temporaries_in_the_heap() -> None:
    if not _glibc():  # (elsewhere malloc is left alone)
        assert tune_malloc() is False
        return
    assert tune_malloc() is True  # (in this process too: the values glibc adopts itself)
    plain, tuned = _faulted_mb("numpy"), _faulted_mb("envshade")
    assert plain > 15.0 and tuned < 6.0, (plain, tuned)
    # The user's own settings win: envshade leaves malloc alone.
    assert _faulted_mb("envshade", ENVSHADE_MALLOC="default") > 15.0
    assert _faulted_mb("envshade", MALLOC_TRIM_THRESHOLD_="131072") > 15.0


def test_tune_malloc_respects_the_user(monkeypatch: pytest.MonkeyPatch) -> None:
    for name, value in (("ENVSHADE_MALLOC", "default"), ("MALLOC_MMAP_THRESHOLD_", "65536"),
                        ("MALLOC_TRIM_THRESHOLD_", "65536")):  # fmt: skip
        with monkeypatch.context() as m:
            m.setenv(name, value)
            assert tune_malloc() is False
