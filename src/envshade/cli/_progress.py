"""Progress bars on stderr: drawn only when stderr is a terminal, never with ``-q/--quiet``.

``-q/--quiet`` is accepted by every command (added in :mod:`envshade.cli.main`); it sets the
flag read here, so no command needs its own option.
"""

from __future__ import annotations

import sys
from typing import Any

_quiet = False


def set_quiet(value: bool) -> None:
    """Set (or clear) the ``-q/--quiet`` flag of this run."""
    global _quiet
    _quiet = bool(value)


def is_quiet() -> bool:
    """True with ``-q/--quiet``."""
    return _quiet


def show_progress(quiet: bool = False) -> bool:
    """Whether to draw progress: stderr is a terminal and neither ``quiet`` nor ``-q``."""
    isatty = getattr(sys.stderr, "isatty", None)
    return not (quiet or _quiet) and bool(isatty and isatty())


def progress_bar(*columns: Any, transient: bool = False, quiet: bool = False) -> Any:
    """A rich ``Progress`` on stderr, disabled off a terminal or with ``-q`` (or ``quiet``)."""
    from rich.console import Console
    from rich.progress import Progress

    return Progress(
        *columns,
        console=Console(stderr=True),
        transient=transient,
        disable=not show_progress(quiet),
    )
