"""Reading input files, with one-line errors that name the file."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path
from typing import Any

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


def read_toml(path: str | os.PathLike[str], what: str = "file") -> dict[str, Any]:
    """A TOML file's tables; EnvshadeError "PATH: no such WHAT", "is a directory", "cannot
    read (...)" or "malformed TOML (...)" in one line."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise EnvshadeError(f"{p}: no such {what}") from None
    except IsADirectoryError:
        raise EnvshadeError(f"{p}: is a directory (a {what} is expected)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise EnvshadeError(f"{p}: cannot read ({exc})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise EnvshadeError(f"{p}: malformed TOML ({' '.join(str(exc).split())})") from None
