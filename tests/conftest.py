"""Shared test fixtures and switches."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# ../shared beside the checkout (CI lays a copy there); ENVSHADE_SHARED points elsewhere.
SHARED = Path(os.environ.get("ENVSHADE_SHARED", Path(__file__).resolve().parents[2] / "shared"))
HDRI = SHARED / "data" / "hdri"

requires_gl = pytest.mark.skipif(
    os.environ.get("ENVSHADE_SKIP_GL") == "1", reason="ENVSHADE_SKIP_GL=1"
)


def shared_panoramas() -> list[Path]:
    """The six CC0 panoramas in ../shared/data/hdri (required: tests fail if missing)."""
    paths = sorted(HDRI.glob("*.hdr"))
    assert paths, f"missing shared panoramas in {HDRI}"
    return paths


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--regen-golden",
        action="store_true",
        default=False,
        help="rewrite the golden images of tests/render instead of comparing with them",
    )
