"""load_env / save_env in every layout, layout detection, bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envshade import EnvshadeError, load_env, save_env
from envshade.envmap import ALL_LAYOUTS, CubeMap, LatLongMap, convert
from envshade.io import load_env_layout, write_image


def env32() -> LatLongMap:
    rng = np.random.default_rng(3)
    return LatLongMap(rng.random((32, 64, 3)).astype(np.float32) * 4)


@pytest.mark.parametrize("ext", [".exr", ".hdr"])
@pytest.mark.parametrize("layout", ALL_LAYOUTS)
def test_save_load_every_layout_with_no_hint(tmp_path: Path, layout: str, ext: str) -> None:
    # The file records its layout: it reads back as written, with no hint, power kept.
    env = convert(env32(), layout, 16)
    target = tmp_path / f"sky{ext}"
    paths = save_env(env, target, layout=layout)
    assert len(paths) == (6 if layout == "faces" else 1) and all(p.is_file() for p in paths)
    back, found = load_env_layout(target if layout == "faces" else paths[0])
    assert found == ("hcross" if layout == "cube" else layout)
    assert type(back) is type(env)
    if ext == ".exr":
        assert np.array_equal(back.data, env.data)
    else:  # RGBE: 8 bits of mantissa under the texel's largest channel
        err = np.abs(back.data - env.data).max(axis=-1)
        assert (err <= env.data.max(axis=-1) / 64 + 1e-6).all()
        np.testing.assert_allclose(back.power(), env.power(), rtol=1e-2)


def test_faces_named_by_one_face_and_hdr(tmp_path: Path) -> None:
    cube = convert(env32(), "cube", 8)
    paths = save_env(cube, tmp_path / "room.hdr", layout="faces")
    assert [p.name for p in paths][:2] == ["room_px.hdr", "room_nx.hdr"]
    back = load_env(tmp_path / "room_nz.hdr", layout="faces")
    assert isinstance(back, CubeMap) and np.allclose(back.data, cube.data, atol=0.02)


def test_save_converts_and_sizes(tmp_path: Path) -> None:
    (p,) = save_env(env32(), tmp_path / "c.exr", layout="vcross", size=8)
    back = load_env(p)
    assert isinstance(back, CubeMap) and back.size == 8


def test_auto_rejects_5_by_3_and_square(tmp_path: Path) -> None:
    write_image(tmp_path / "odd.exr", np.ones((30, 50, 3), np.float32))
    with pytest.raises(EnvshadeError, match=r"odd.exr: cannot detect the layout of a 50x30"):
        load_env(tmp_path / "odd.exr")
    write_image(tmp_path / "sq.exr", np.ones((16, 16, 3), np.float32))
    with pytest.raises(EnvshadeError, match="spheremap or octahedral. with layout="):
        load_env(tmp_path / "sq.exr")


def test_nonfinite_named_or_fixed(tmp_path: Path) -> None:
    img = np.ones((8, 16, 3), np.float32)
    img[2, 5, 1] = np.nan
    img[7, 0, 0] = np.inf
    write_image(tmp_path / "nan.exr", img)
    with pytest.raises(EnvshadeError, match=r"2 non-finite texels .*row 2, column 5"):
        load_env(tmp_path / "nan.exr")
    with pytest.warns(UserWarning, match="replaced 2 non-finite"):
        env = load_env(tmp_path / "nan.exr", fix_nonfinite=True)
    assert np.isfinite(env.data).all() and env.data[2, 5, 1] == 0


def test_bad_files(tmp_path: Path) -> None:
    (tmp_path / "notes.hdr").write_text("hello, not an image")
    with pytest.raises(EnvshadeError, match="notes.hdr"):
        load_env(tmp_path / "notes.hdr")
    good = tmp_path / "good.hdr"
    write_image(good, np.ones((64, 128, 3), np.float32))
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(EnvshadeError, match="cut.hdr"):
        load_env(cut)
    with pytest.raises(EnvshadeError, match="layout=.globe. is not a layout"):
        load_env(good, layout="globe")
    with pytest.raises(EnvshadeError, match="wrong.exr: cannot read a 16x8 image as mirrorball"):
        write_image(tmp_path / "wrong.exr", np.ones((8, 16, 3), np.float32))
        load_env(tmp_path / "wrong.exr", layout="mirrorball")
