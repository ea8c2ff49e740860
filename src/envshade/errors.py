"""The one exception type for user mistakes: the CLI prints its message as one line, exit 2."""

from __future__ import annotations


class EnvshadeError(ValueError):
    """Bad input from the user (a file, a parameter). The message names the file and problem."""
