"""Shader parameters, colours, ramps (stops, bands, images), scene transforms, torus."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.io import write_image
from envshade.render.params import parse_color, parse_ramp, resolve_params
from envshade.render.scene import torus, transform_matrix
from envshade.shade import ramp, sample_ramp


def test_colours() -> None:
    assert parse_color("1,0.5,0") == (1.0, 0.5, 0.0)
    assert parse_color(0.25) == (0.25, 0.25, 0.25)
    assert parse_color("#ffffff") == pytest.approx((1.0, 1.0, 1.0))
    assert parse_color("#808080")[0] == pytest.approx(0.2158605, abs=1e-6)  # sRGB decoded
    for bad in ("#12", "1,2", "nope", "1,nan,0"):
        with pytest.raises(EnvshadeError):
            parse_color(bad)


def test_ramps_bands_stops_and_image(tmp_path: Path) -> None:
    bands = parse_ramp("red,green,blue")
    np.testing.assert_array_equal(bands, np.eye(3, dtype=np.float32))
    stops = parse_ramp("0:black,1:white")
    assert stops.shape == (256, 3)
    np.testing.assert_allclose(stops[:, 0], (np.arange(256) + 0.5) / 256, atol=1e-6)
    img = np.zeros((3, 4, 3), np.float32)
    img[1] = [[0, 0, 0], [0.25, 0.25, 0.25], [0.5, 0.5, 0.5], [1, 1, 1]]
    path = tmp_path / "ramp.exr"
    write_image(path, img)
    np.testing.assert_allclose(parse_ramp(str(path))[:, 0], [0, 0.25, 0.5, 1])
    with pytest.raises(EnvshadeError):
        parse_ramp("0:red,blue")


def test_sample_ramp_follows_gl_rules() -> None:
    t = ramp([(0, 0, 0), (1, 1, 1)])
    np.testing.assert_array_equal(
        sample_ramp(t, [0.0, 0.49, 0.5, 1.0], "nearest")[:, 0], [0, 0, 1, 1]
    )
    np.testing.assert_allclose(
        sample_ramp(t, [0.0, 0.25, 0.5, 0.75, 1.0], "linear")[:, 0], [0, 0, 0.5, 1, 1]
    )


def test_resolve_params() -> None:
    p = resolve_params("toon", {"outline": "3", "light": "0,2,0", "ramp_filter": "linear"})
    assert p["outline"] == 3.0 and p["light"] == (0.0, 1.0, 0.0)
    assert resolve_params("toon")["light"] == "env"
    with pytest.raises(EnvshadeError, match="unknown parameter"):
        resolve_params("mirror", {"albedo": 1})
    with pytest.raises(EnvshadeError, match="nearest, linear"):
        resolve_params("toon", {"ramp_filter": "cubic"})
    with pytest.raises(EnvshadeError, match="must be >= 1 and <= 256, got 300"):
        resolve_params("lights", {"lights": 300})


def test_transform_and_torus() -> None:
    m = transform_matrix((1, 2, 3), (0, 90, 0), 2.0)
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 2, 1, 1], atol=1e-12)  # +X -> -Z, x2
    t = torus(1.0, 0.35, 32, 16)
    r_xz = np.hypot(t.vertices[:, 0], t.vertices[:, 2])
    assert r_xz.min() == pytest.approx(0.65) and r_xz.max() == pytest.approx(1.35)
    assert np.abs(t.vertices[:, 1]).max() == pytest.approx(0.35)
    assert t.normals is not None
    np.testing.assert_allclose(np.linalg.norm(t.normals, axis=1), 1.0)
