"""Issue 13: 500 fuzz cases per parser (bench/fuzz.py) raise nothing but EnvshadeError."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

FUZZ = Path(__file__).resolve().parents[2] / "bench" / "fuzz.py"


def _fuzz_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("envshade_bench_fuzz", FUZZ)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


fuzz = _fuzz_module()


@pytest.mark.parametrize("parser", list(fuzz.PARSERS))
def test_500_fuzz_cases_raise_only_envshade_errors(parser: str) -> None:
    res = fuzz.fuzz(parser, 500, seed_value=13)
    assert res.cases == 500
    assert not res.failures, "\n\n".join(f"{case}\n{tb}" for case, tb in res.failures[:3])
    # both paths are exercised: valid files are read, hostile ones refused
    assert res.accepted >= 25 and res.refused >= 25, (res.accepted, res.refused)
