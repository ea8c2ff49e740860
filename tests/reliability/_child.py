"""Run ``envshade`` in a child process: a full disk (RLIMIT_FSIZE), signals, kill -9, a pty."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from envshade.io import write_image

CMD = [sys.executable, "-m", "envshade.cli"]


def _limit(nbytes: int | None) -> Callable[[], None] | None:
    if nbytes is None:
        return None

    def pre() -> None:  # a full disk: writes past nbytes fail with EFBIG (SIGXFSZ is ignored)
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return pre


def env(**extra: str) -> dict[str, str]:
    e = dict(os.environ)
    e.pop("ENVSHADE_TEST_WRITE_PAUSE", None)
    e.update(extra)
    return e


def run(
    args: list[str], fsize: int | None = None, timeout: float = 120, **extra: str
) -> subprocess.CompletedProcess[str]:
    """Run ``envshade ARGS`` to the end (stdout/stderr captured as text)."""
    return subprocess.run(
        CMD + args,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=_limit(fsize),
        env=env(**extra),
    )


def start(args: list[str], **extra: str) -> subprocess.Popen[str]:
    """Start ``envshade ARGS`` (for kill -9 and signals)."""
    return subprocess.Popen(
        CMD + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env(**extra)
    )


def wait_for(cond: Callable[[], bool], proc: subprocess.Popen[str], timeout: float = 60) -> None:
    """Poll ``cond`` until true (the child must still run)."""
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, f"the child ended early: {proc.communicate()}"
        assert time.monotonic() - t0 < timeout, "timed out waiting"
        time.sleep(0.01)


def one_error_line(res: subprocess.CompletedProcess[str] | tuple[int, str], code: int = 2) -> str:
    """Assert exit ``code`` and exactly one line on stderr, ``envshade: error: ...``."""
    rc, err = (res.returncode, res.stderr) if not isinstance(res, tuple) else res
    lines = err.strip("\n").splitlines()
    assert rc == code, (rc, err)
    assert len(lines) == 1 and lines[0].startswith("envshade: error: "), err
    assert "Traceback" not in err
    return lines[0]


def leftovers(folder: Path) -> list[str]:
    """Temporary files or folders (ours are hidden: ``.NAME.tmp-PID-XXXX``) in ``folder``."""
    return sorted(p.name for p in folder.iterdir() if ".tmp-" in p.name or p.name.startswith("."))


def small_hdr(path: Path, seed: int = 0) -> Path:
    """A 64 x 32 lat-long radiance map with a bright spot (positive, finite)."""
    rng = np.random.default_rng(seed)
    img = rng.uniform(0.05, 1.0, (32, 64, 3)).astype(np.float32)
    img[6:9, 40:43] = 200.0
    write_image(path, img)
    return path


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every visible file of ``folder`` with its bytes."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def limit_file_size(nbytes: int) -> Callable[[], None]:
    """A ``preexec_fn``: a full disk after ``nbytes`` bytes of any one file."""
    pre = _limit(nbytes)
    assert pre is not None
    return pre
