"""Reading input files, with one-line errors that name the file."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import EnvshadeError


def require_file(path: str | os.PathLike[str]) -> Path:
    """``path`` as a Path if it names a readable file's place; else EnvshadeError
    "PATH: no such file" / "PATH: is a directory (a file is expected)"."""
    p = Path(path)
    if p.is_dir():
        raise EnvshadeError(f"{p}: is a directory (a file is expected)")
    if not p.exists():
        raise EnvshadeError(f"{p}: no such file")
    return p


def read_text(path: str | os.PathLike[str], errors: str = "strict") -> str:
    """The file's UTF-8 text; EnvshadeError "PATH: cannot read (...)" if it cannot be read.

    errors : how undecodable bytes are handled (``"strict"``: an error; ``"replace"``: U+FFFD,
             for formats whose non-ASCII text is only names and comments).
    """
    p = require_file(path)
    try:
        return p.read_text(encoding="utf-8", errors=errors)
    except FileNotFoundError:
        raise EnvshadeError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise EnvshadeError(f"{p}: cannot read ({reason})") from exc
