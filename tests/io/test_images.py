from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.io import TONEMAPS, read_image, srgb_decode, srgb_encode, tonemap, write_image


def _hdr_image() -> np.ndarray:
    rng = np.random.default_rng(0)
    return (np.exp(rng.normal(0, 3, size=(17, 23, 3)))).astype(np.float32)


def test_exr_round_trip_is_exact(tmp_path: Path) -> None:
    img = _hdr_image()
    back = read_image(write_image(tmp_path / "a.exr", img))
    assert back.dtype == np.float32 and np.array_equal(back, img)


def test_hdr_round_trip_within_rgbe_precision(tmp_path: Path) -> None:
    img = _hdr_image()
    back = read_image(write_image(tmp_path / "a.hdr", img))
    # RGBE: an 8-bit mantissa per channel sharing the exponent of the largest channel.
    err = np.abs(back - img) / img.max(axis=-1, keepdims=True)
    assert err.max() <= 2.0**-7


def test_png_is_tonemapped_srgb(tmp_path: Path) -> None:
    ramp = np.linspace(0, 1, 256, dtype=np.float32)[None, :, None].repeat(3, -1).repeat(4, 0)
    back = read_image(write_image(tmp_path / "a.png", ramp, tonemap_op="clamp"))
    assert np.abs(back - ramp).max() < 0.01  # 8-bit sRGB quantisation, decoded to linear
    jpg = read_image(write_image(tmp_path / "a.jpg", ramp, tonemap_op="clamp"))
    assert np.abs(jpg - ramp).mean() < 0.02


def test_tonemaps_are_monotone_in_unit_range() -> None:
    x = np.geomspace(1e-4, 1e4, 200, dtype=np.float32)
    for op in TONEMAPS:
        y = tonemap(x, 0.0, op)
        assert y.min() >= 0 and y.max() <= 1 and np.all(np.diff(y) >= 0)
    assert np.allclose(tonemap(np.float32(0.5), 1.0, "clamp"), 1.0)
    x = np.linspace(0, 1, 101)
    assert np.allclose(srgb_decode(srgb_encode(x)), x, atol=1e-6)


def test_bad_images_name_the_file(tmp_path: Path) -> None:
    junk = tmp_path / "junk.hdr"
    junk.write_text("hello")
    with pytest.raises(EnvshadeError, match="junk.hdr"):
        read_image(junk)
    good = write_image(tmp_path / "g.hdr", _hdr_image())
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(EnvshadeError, match="cut.hdr"):
        read_image(cut)
    with pytest.raises(EnvshadeError, match="no such file"):
        read_image(tmp_path / "missing.exr")
    with pytest.raises(EnvshadeError, match="unsupported"):
        write_image(tmp_path / "x.bmpx", _hdr_image())
