import pytest

from envshade.errors import EnvshadeError
from envshade.io.meshes import read_obj, read_obj_tags

OBJ = """v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3 4
t crease 2/1/0 0 1 2.5
t crease 3/2/0 1 2 3 1.0 4.0
t corner 1/1/0 3 10
t interpolateboundary 1/0/0 2
"""


def test_tags(tmp_path) -> None:
    p = tmp_path / "q.obj"
    p.write_text(OBJ)
    t = read_obj_tags(p)
    assert t.creases == {(0, 1): 2.5, (1, 2): 1.0, (2, 3): 4.0}
    assert t.corners == {3: 10.0}
    assert t.boundary == "edge-only"
    assert read_obj(p).n_faces == 1  # read_obj unchanged


def test_bad_tags(tmp_path) -> None:
    p = tmp_path / "b.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nt crease 2/1/0 0 7 1\n")
    with pytest.raises(EnvshadeError, match="b.obj: crease \\(0, 7\\)"):
        read_obj_tags(p)
    p.write_text("v 0 0 0\nt crease 2/1/0 0 x 1\n")
    with pytest.raises(EnvshadeError, match="b.obj:2: malformed tag"):
        read_obj_tags(p)
