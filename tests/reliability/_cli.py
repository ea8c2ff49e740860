"""Running the ``envshade`` command in this process and checking a refusal."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from envshade.cli.main import main


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``envshade ARGS`` run in this process."""
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def refused(
    capsys: pytest.CaptureFixture[str], *args: object, out: Path | None = None, match: str = ""
) -> str:
    """Assert exit 2, one ``envshade: error:`` line on stderr matching ``match`` and nothing
    at ``out``; returns the line."""
    code, _, err = run(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("envshade: error: "), err
    assert re.search(match, lines[0]), lines[0]
    if out is not None:
        assert not out.exists(), f"{out} was written"
    return lines[0]
