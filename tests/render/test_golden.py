"""Golden images: the teapot with every shader under the embedded studio, on llvmpipe.

Compared as 8-bit sRGB after ACES tone mapping. Tolerance: at most 0.5 % of the pixels may
differ by more than 3 levels in any channel, and the mean absolute difference stays below 0.5
level (MSAA resolve and rasterisation rules may differ slightly between Mesa versions).
``pytest --regen-golden`` rewrites the references; on failure a diff image (absolute
difference x 8) is written next to the test's temporary directory and named in the message.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envshade.io import load_env, to_uint8, tonemap
from envshade.render import SHADERS
from envshade.render.gl import Renderer
from tests.conftest import requires_gl
from tests.render.conftest import CAMERA

GOLDEN = Path(__file__).parent / "golden"
SIZE = (120, 90)


def _read_png(path: Path) -> np.ndarray:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    return np.asarray(buf.get_pixels(oiio.UINT8))[..., :3]


def _write_png(path: Path, img: np.ndarray) -> None:
    import OpenImageIO as oiio

    path.parent.mkdir(parents=True, exist_ok=True)
    h, w, c = img.shape
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(w, h, c, oiio.UINT8))
    out.write_image(np.ascontiguousarray(img))
    out.close()


@pytest.fixture(scope="module")
def golden_renderer():  # type: ignore[no-untyped-def]
    r = Renderer(SIZE, msaa=4)
    yield r
    r.release()


CASES = [(s, s, None) for s in SHADERS] + [("toon_edges", "toon", {"edges": 1})]


@requires_gl
@pytest.mark.parametrize(("name", "shader", "params"), CASES, ids=[c[0] for c in CASES])
def test_golden_teapot(name, shader, params, golden_renderer, pot, request, tmp_path) -> None:  # type: ignore[no-untyped-def]
    img = golden_renderer.render(pot, load_env(), CAMERA, shader=shader, params=params)
    _check(name, to_uint8(tonemap(img, 0.0, "aces")), request, tmp_path)


def _check(name: str, got: np.ndarray, request, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    ref_path = GOLDEN / f"teapot_{name}.png"
    if request.config.getoption("--regen-golden"):
        _write_png(ref_path, got)
        return
    assert ref_path.exists(), f"missing {ref_path}; run pytest --regen-golden"
    ref = _read_png(ref_path)
    diff = np.abs(got.astype(np.int16) - ref.astype(np.int16))
    bad = (diff.max(-1) > 3).mean()
    mean = diff.mean()
    if bad > 0.005 or mean > 0.5:
        out = tmp_path / f"teapot_{name}_diff.png"
        _write_png(out, np.clip(diff * 8, 0, 255).astype(np.uint8))
        _write_png(tmp_path / f"teapot_{name}_got.png", got)
        pytest.fail(
            f"{name}: {bad:.2%} pixels off by > 3 levels, mean {mean:.2f}; diff image {out}"
        )


EDGE_SIZES = [(160, 120), (400, 300)]


@requires_gl
@pytest.mark.parametrize("size", EDGE_SIZES, ids=[f"{w}x{h}" for w, h in EDGE_SIZES])
def test_golden_edges_at_two_sizes(size, pot, request, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """Anti-aliased screen-space edges (and hull outlines) of the toon teapot."""
    r = Renderer(size, msaa=4)
    try:
        img = r.render(pot, load_env(), CAMERA, shader="toon", params={"edges": 1.0, "outline": 0})
    finally:
        r.release()
    _check(f"edges_{size[0]}", to_uint8(tonemap(img, 0.0, "aces")), request, tmp_path)
