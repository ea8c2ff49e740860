"""Running ``envshade`` as a hostile user would: bounded time and memory, one-line errors."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

#: Address-space limit of the child process: a blow-up fails the test instead of the machine.
MEMORY_LIMIT = 6 * 2**30
TIME_LIMIT = 60


def _limit() -> None:  # pragma: no cover (runs in the child)
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def envshade(*args: str) -> subprocess.CompletedProcess[str]:
    """Run the command line under the time and memory limits (a hang raises TimeoutExpired)."""
    # One BLAS thread: thread buffers would count against the address-space limit on big
    # machines; the budget the command plans with is well inside the limit.
    env = dict(os.environ, ENVSHADE_MAX_MEMORY="2G", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return subprocess.run(
        [sys.executable, "-m", "envshade.cli", *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=TIME_LIMIT,
        preexec_fn=_limit,
        env=env,
    )


def refused(r: subprocess.CompletedProcess[str], out: Path, *words: str) -> str:
    """Exit 2, exactly one line on stderr naming ``words``, nothing at ``out``; the line."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("envshade: error: ")
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert not out.exists()
    assert "Traceback" not in r.stderr
    return lines[0]
