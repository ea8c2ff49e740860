"""Symmetric plans (placeholder)."""

from __future__ import annotations


def symmetric_plan(key):  # type: ignore[no-untyped-def]
    return None
