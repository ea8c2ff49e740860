"""Reading text input files, with one-line errors that name the file."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import EnvshadeError


def read_text(path: str | os.PathLike[str]) -> str:
    """The file's text; EnvshadeError "PATH: cannot read (...)" if it cannot be read or decoded."""
    p = Path(path)
    try:
        return p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise EnvshadeError(f"{p}: cannot read ({exc})") from exc
