from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from envshade.errors import EnvshadeError
from envshade.geom import Mesh
from envshade.io import read_mesh, write_mesh

V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0, 0], [2, 1, 0.5]], float)
F = [[0, 1, 2, 3], [1, 4, 5, 2], [2, 5, 3]]


@pytest.mark.parametrize("ext", [".obj", ".ply"])
def test_round_trip_keeps_quads(tmp_path: Path, ext: str) -> None:
    uv = V[:, :2] / 2
    m = Mesh(V, F, uvs=uv)
    m = m.replace(normals=m.vertex_normals())
    p = write_mesh(tmp_path / f"m{ext}", m)
    back = read_mesh(p)
    assert back.face_sizes.tolist() == [4, 4, 3]
    assert [f.tolist() for f in back.faces] == F
    assert np.array_equal(back.vertices, V)
    assert back.uvs is not None and np.allclose(back.uvs, uv)
    assert back.normals is not None and np.allclose(back.normals, m.normals)  # type: ignore[arg-type]
    assert list(tmp_path.iterdir()) == [p]  # no temporary file left


def test_bad_mesh_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    with pytest.raises(EnvshadeError, match="bad.obj"):
        read_mesh(bad)
    junk = tmp_path / "junk.ply"
    junk.write_bytes(b"not a ply at all")
    with pytest.raises(EnvshadeError, match="junk.ply"):
        read_mesh(junk)
    with pytest.raises(EnvshadeError, match="unsupported"):
        read_mesh(tmp_path / "x.stl")
