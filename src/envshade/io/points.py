"""Point lists as text: CSV (commas) or whitespace-separated columns, one point a line.

Blank lines and lines starting with ``#`` are skipped; a first line that is not numeric is a
header and skipped too. Every other line must hold the same number (>= 1) of numbers; "nan"
and "inf" are read as such (the fitting checks refuse them with their count and place).
"""

from __future__ import annotations

import os

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError
from .textfiles import read_text

__all__ = ["read_points"]


def _fields(line: str) -> list[str]:
    return line.replace(",", " ").replace(";", " ").split()


def read_points(path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """Points (n, dim) float64 from a CSV / whitespace text file; EnvshadeError naming the file
    and line on a malformed line or a ragged column count."""
    text = read_text(path)
    rows: list[list[float]] = []
    lines: list[int] = []
    first = True
    for no, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        f = _fields(line)
        try:
            vals = [float(x) for x in f]
        except ValueError:
            if first:  # a header line
                first = False
                continue
            msg = f"{path}: line {no}: not a list of numbers: {line[:60]!r}"
            raise EnvshadeError(msg) from None
        first = False
        if rows and len(vals) != len(rows[0]):
            raise EnvshadeError(
                f"{path}: line {no}: {len(vals)} numbers, but line {lines[0]} has {len(rows[0])}"
            )
        rows.append(vals)
        lines.append(no)
    if not rows:
        raise EnvshadeError(f"{path}: no points in the file")
    return np.array(rows, dtype=np.float64)
