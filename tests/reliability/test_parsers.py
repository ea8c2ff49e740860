"""Issue 13, parsers: OBJ, PLY (ascii and binary) and surface JSON read correctly or fail with
one line that names the user's file and the problem (exit 2 from the command line)."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from envshade.cli.main import main
from envshade.errors import EnvshadeError
from envshade.io.meshes import read_mesh, read_obj, read_obj_tags, read_ply
from envshade.io.surface_json import read_surfaces

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
UVS = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
NRMS = "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n"


def cli_fails(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    """Run ``envshade ARGS`` in this process; it must exit 2 with one line on stderr."""
    capsys.readouterr()
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    err = capsys.readouterr().err
    assert exc.value.code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envshade: error: "), err
    return lines[0]


# -- OBJ -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "faces, has_uv, has_n",
    [
        ("f 1 2 3 4\n", False, False),
        ("f 1/1 2/2 3/3 4/4\n", True, False),
        ("f 1//1 2//2 3//3 4//4\n", False, True),
        ("f 1/1/1 2/2/2 3/3/3 4/4/4\n", True, True),
        ("f -4/-4/-4 -3/-3/-3 -2/-2/-2 -1/-1/-1\n", True, True),  # relative indices
        ("f 1/-4 -3/2 3/-2 -1/4  # a comment\n", True, False),  # mixed
    ],
)
def test_obj_index_forms(tmp_path: Path, faces: str, has_uv: bool, has_n: bool) -> None:
    p = tmp_path / "q.obj"
    p.write_text(SQUARE + UVS + NRMS + "o quad\ng g1\ns off\nusemtl m\n" + faces)
    m = read_obj(p)
    assert [f.tolist() for f in m.faces] == [[0, 1, 2, 3]]
    assert (m.uvs is not None) == has_uv and (m.normals is not None) == has_n
    if has_uv:
        assert np.array_equal(m.uvs, [[0, 0], [1, 0], [1, 1], [0, 1]])  # type: ignore[arg-type]


def test_obj_mixed_corner_forms(tmp_path: Path) -> None:
    """Faces of different forms in one file (the corner-by-corner path): uvs and normals are
    kept only when every vertex used has one."""
    p = tmp_path / "m.obj"
    p.write_text(SQUARE + UVS + NRMS + "f 1/1 2/2 3/3\nf 1//1 3//3 4//4\n")
    m = read_obj(p)
    assert [f.tolist() for f in m.faces] == [[0, 1, 2], [0, 2, 3]]
    assert m.uvs is None and m.normals is None  # vertex 4 has no uv, vertex 2 no normal
    p.write_text(SQUARE + UVS + "f 1/1 2/2 3/3\nf 1/4 3/3 4/4\n")
    assert np.array_equal(read_obj(p).uvs, [[0, 0], [1, 0], [1, 1], [0, 1]])  # type: ignore[arg-type]


def test_obj_relative_indices_count_from_the_face(tmp_path: Path) -> None:
    """-1 is the last vertex defined *before* the face, not the last of the file."""
    p = tmp_path / "r.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nv 6 5 5\nv 5 6 5\nf -3 -2 -1\n")
    assert [f.tolist() for f in read_obj(p).faces] == [[0, 1, 2], [3, 4, 5]]


def test_obj_vertex_colours_and_w_are_read(tmp_path: Path) -> None:
    p = tmp_path / "c.obj"
    p.write_text("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 1.0\nvt 0.5\nf 1/1 2/1 3/1\n")
    m = read_obj(p)
    assert np.array_equal(m.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    assert np.array_equal(m.uvs, [[0.5, 0]] * 3)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    "text, message",
    [
        (
            SQUARE + "vt 0 0\nf 1/5 2/5 3/5\n",
            "q.obj:6: face corner '1/5' refers to texture coordinate (vt) 5, but the file has 1",
        ),
        (
            SQUARE + "f 1 2 9\n",
            "q.obj:5: face corner '9' refers to vertex (v) 9, but the file has 4",
        ),
        (SQUARE + "f 1 2 -7\n", "q.obj:5: face corner '-7' refers to vertex (v) -7, but only 4"),
        (SQUARE + "f 0 1 2\n", "q.obj:5: face corner '0' refers to index 0"),
        (SQUARE + UVS + "f 1/0 2/1 3/1\n", "q.obj:9: face corner '1/0' refers to index 0"),
        (SQUARE + "f 1 2/1 3\n", "q.obj:5: face corner '2/1' refers to texture coordinate"),
        (SQUARE + "vn 0 0 1\nf 1//2 2//1 3//1\n", "q.obj:6: face corner '1//2' refers to normal"),
        (SQUARE + "f 1 2\n", "q.obj:5: a face needs 3 corners, got 2"),
        (SQUARE + "f 1/1/1/1 2 3\n", "q.obj:5: bad face corner '1/1/1/1'"),
        (SQUARE + "f 1.5 2 3\n", "q.obj:5: bad face corner '1.5'"),
        (SQUARE + "f 99999999999999999999999 2 3\n", "q.obj:5: bad face corner"),
        (SQUARE + "f /1 2 3\n", "q.obj:5: bad face corner '/1'"),
        ("v 0 0 0\nv nan 0 0\nv 0 1 inf\nf 1 2 3\n", "q.obj:2: 2 non-finite values in 'v'"),
        ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "q.obj:2: 'v' needs 3, 4, 6 or 7 numbers, got 2"),
        ("v 0 0 0\nv 1 0 x\nv 0 1 0\nf 1 2 3\n", "q.obj:2: 'v': 'x' is not a number"),
        (SQUARE + "vn 0 nan 1\nf 1//1 2//1 3//1\n", "q.obj:5: 1 non-finite value in 'vn'"),
        (SQUARE + "curv 0 1 1 2\n", "q.obj:5: free-form geometry ('curv') is not supported"),
        (SQUARE + "frobnicate 1\nf 1 2 3\n", "q.obj:5: unknown OBJ record 'frobnicate'"),
        (SQUARE, "q.obj: no faces"),
        ("# empty\n", "q.obj: no vertices"),
    ],
)
def test_obj_errors_name_file_line_and_index(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    p = tmp_path / "q.obj"
    p.write_text(text)
    with pytest.raises(EnvshadeError) as exc:
        read_obj(p)
    assert message in str(exc.value) and str(exc.value).startswith(str(p))
    line = cli_fails(capsys, "check", str(p))
    assert message in line


def test_obj_nan_names_count_and_location(tmp_path: Path) -> None:
    p = tmp_path / "n.obj"
    p.write_text(SQUARE + "v 0 nan 0\nv nan nan 1\nf 1 2 3\n")
    with pytest.raises(EnvshadeError, match=r"n.obj:5: 3 non-finite values in 'v' records \(first"):
        read_obj(p)


def test_obj_undecodable_bytes_in_comments_are_fine(tmp_path: Path) -> None:
    p = tmp_path / "latin.obj"
    p.write_bytes(b"# caf\xe9\no caf\xe9\n" + (SQUARE + "f 1 2 3\n").encode())
    assert read_obj(p).n_faces == 1


@pytest.mark.parametrize(
    "tag, message",
    [
        ("t interpolateboundary 1/0/0 0", "1 (edge-and-corner) or 2 (edge-only), got 0 (0, none"),
        ("t interpolateboundary 1/0/0 3", "interpolateboundary takes one int, 1 (edge-and-corner)"),
        ("t interpolateboundary 0/1/0 1.0", "got other values"),
        ("t interpolateboundary 1/0/0", "declares 1 ints, 0 floats and 0 strings but has 0"),
        ("t hole 1/0/0 0", "unsupported tag 'hole'"),
        ("t facevaryingpropagatecorners 1/0/0 1", "unsupported tag 'facevaryingpropagatecorners'"),
        ("t creaze 2/1/0 0 1 2", "unsupported tag 'creaze'"),
        ("t crease", "malformed tag"),
        ("t crease 2/1/0 0 1 2 7", "but has 4 values"),
        ("t crease 2/1/0 0 1 nan", "sharpness must be finite and >= 0"),
        ("t corner 1/1/0 0 -1", "sharpness must be finite and >= 0"),
        ("t corner 1/1/1 0 1 x", "takes no string values"),
    ],
)
def test_unknown_or_bad_tags_are_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], tag: str, message: str
) -> None:
    p = tmp_path / "t.obj"
    p.write_text(SQUARE + "f 1 2 3 4\n" + tag + "\n")
    with pytest.raises(EnvshadeError) as exc:
        read_obj_tags(p)
    assert str(exc.value).startswith(f"{p}:6: ") and message in str(exc.value)
    out = tmp_path / "o.obj"
    assert message in cli_fails(capsys, "subdivide", str(p), "-o", str(out))
    assert not out.exists()


def test_interpolateboundary_is_read(tmp_path: Path) -> None:
    """OpenSubdiv's shape notation (1 edge-and-corner, 2 edge-only, as its Hbr loader reads
    them) and RenderMan's value-less form ("on": edge-and-corner), which was ignored."""
    p = tmp_path / "t.obj"
    for tag, name in (("1/0/0 1", "edge-and-corner"), ("1/0/0 2", "edge-only"),
                      ("0/0/0", "edge-and-corner")):  # fmt: skip
        p.write_text(SQUARE + f"f 1 2 3 4\nt interpolateboundary {tag}\n")
        assert read_obj_tags(p).boundary == name
    p.write_text(SQUARE + "f 1 2 3 4\n")
    assert read_obj_tags(p).boundary is None


# -- PLY -------------------------------------------------------------------------------------

V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]], np.float64)
F = [[0, 1, 2, 3], [0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]


def _trimesh_ply(tmp_path: Path, encoding: str) -> Path:
    """A PLY as trimesh writes it (triangles, float32, normals and RGBA colours)."""
    import trimesh

    tm = trimesh.Trimesh(V, [[0, 1, 2], [0, 2, 3], [0, 1, 4]], process=False)
    tm.visual.vertex_colors = [200, 10, 10, 255]
    p = tmp_path / f"trimesh_{encoding}.ply"
    p.write_bytes(trimesh.exchange.ply.export_ply(tm, encoding=encoding, vertex_normal=True))
    return p


def _blender_ply(tmp_path: Path, binary: bool, face_list: str = "vertex_indices") -> Path:
    """A PLY laid out as Blender's exporter writes it: x y z nx ny nz s t red green blue alpha,
    an ``edge`` element for loose edges, a ``list uchar uint`` face list (quads kept)."""
    fmt = "binary_little_endian" if binary else "ascii"
    n = np.tile([0.0, 0.0, 1.0], (len(V), 1))
    st = V[:, :2]
    head = (
        f"ply\nformat {fmt} 1.0\ncomment Created in Blender version 4.2.0\n"
        f"element vertex {len(V)}\n"
        + "".join(f"property float {c}\n" for c in ("x", "y", "z", "nx", "ny", "nz", "s", "t"))
        + "".join(f"property uchar {c}\n" for c in ("red", "green", "blue", "alpha"))
        + f"element face {len(F)}\nproperty list uchar uint {face_list}\n"
        + "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    )
    rows = np.hstack([V, n, st]).astype(np.float32)
    if binary:
        body = b"".join(struct.pack("<8f4B", *r, 255, 128, 0, 255) for r in rows)
        body += b"".join(struct.pack(f"<B{len(f)}I", len(f), *f) for f in F)
        body += struct.pack("<2i", 0, 2)
    else:
        text = "".join(" ".join(f"{x:g}" for x in r) + " 255 128 0 255\n" for r in rows)
        text += "".join(f"{len(f)} " + " ".join(map(str, f)) + "\n" for f in F) + "0 2\n"
        body = text.encode()
    p = tmp_path / f"blender_{face_list}_{fmt}.ply"
    p.write_bytes(head.encode() + body)
    return p


@pytest.mark.parametrize("encoding", ["ascii", "binary"])
def test_ply_written_by_trimesh(tmp_path: Path, encoding: str) -> None:
    m = read_ply(_trimesh_ply(tmp_path, encoding))
    assert np.allclose(m.vertices, V) and m.normals is not None and m.uvs is None
    assert [f.tolist() for f in m.faces] == [[0, 1, 2], [0, 2, 3], [0, 1, 4]]


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("face_list", ["vertex_indices", "vertex_index"])
def test_ply_in_blenders_layout(tmp_path: Path, binary: bool, face_list: str) -> None:
    m = read_ply(_blender_ply(tmp_path, binary, face_list))
    assert np.allclose(m.vertices, V)
    assert [f.tolist() for f in m.faces] == F  # quads kept, colours and edges skipped
    assert np.allclose(m.uvs, V[:, :2]) and np.allclose(m.normals, [[0, 0, 1]] * 5)  # type: ignore[arg-type]


def _ply(tmp_path: Path, header: str, body: str, name: str = "b.ply") -> Path:
    p = tmp_path / name
    p.write_text("ply\nformat ascii 1.0\n" + header + "end_header\n" + body)
    return p


VERTS = "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
FACES = "element face 1\nproperty list uchar int vertex_indices\n"
BODY = "0 0 0\n1 0 0\n0 1 0\n"


@pytest.mark.parametrize(
    "header, body, message",
    [
        (VERTS, BODY, "no faces (a point cloud?)"),
        (VERTS + "element face 0\nproperty list uchar int vertex_indices\n", BODY, "no faces"),
        (
            "element vertex 3\nproperty float x\nproperty float y\n" + FACES,
            "0 0\n1 0\n0 1\n3 0 1 2\n",
            "the vertex element has no z (it has x, y)",
        ),
        (
            VERTS + "element face 1\nproperty list uchar int corners\n",
            BODY + "3 0 1 2\n",
            "no list property vertex_indices or vertex_index (it has corners)",
        ),
        (VERTS + FACES, BODY + "3 0 1 7\n", "face 0 refers to vertex 7, but the file has 3"),
        (VERTS + FACES, BODY + "3 0 1 -1\n", "face 0 refers to vertex -1"),
        (VERTS + FACES, BODY + "2 0 1\n", "face 0 has 2 corners"),
        (VERTS + FACES, "0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "1 non-finite value in vertex coord"),
        (VERTS + FACES, BODY, "declares 1 'face' elements, more than the file's 18 bytes"),
        (VERTS + FACES, BODY + "3 0 1\n", "malformed PLY data"),
        (VERTS + FACES, "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n", "malformed PLY data"),
        (VERTS.replace("3", "1000000000000"), BODY, "declares 1000000000000 'vertex' elements"),
        (VERTS.replace("3", "-2") + FACES, BODY + "3 0 1 2\n", "declares -2 'vertex' elements"),
        ("element face 1\nproperty list uchar int vertex_indices\n", "3 0 1 2\n", "no 'vertex'"),
        (
            VERTS + "element face 1\nproperty list uchar float vertex_indices\n",
            BODY + "3 0 1 2\n",
            "face vertex_indices must hold integers",
        ),
    ],
)
def test_ply_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], header: str, body: str, message: str
) -> None:
    p = _ply(tmp_path, header, body)
    with pytest.raises(EnvshadeError) as exc:
        read_mesh(p)
    assert str(exc.value).startswith(f"{p}: ") and message in str(exc.value)
    assert message in cli_fails(capsys, "check", str(p))


def test_ply_extra_properties_are_skipped(tmp_path: Path) -> None:
    """Properties before, between and after x y z and on faces do not shift the columns."""
    head = (
        "element vertex 3\nproperty uchar flags\nproperty double x\nproperty float quality\n"
        "property double y\nproperty double z\nproperty list uchar float junk\n"
        "element face 1\nproperty uchar kind\nproperty list uchar uint vertex_indices\n"
        "property float area\n"
    )
    body = "7 0 9 0 0 2 1 1\n7 1 9 0 0 0\n7 0 9 1 0.5 1 3\n4 3 0 1 2 0.5\n"
    m = read_mesh(_ply(tmp_path, head, body))
    assert np.array_equal(m.vertices, [[0, 0, 0], [1, 0, 0], [0, 1, 0.5]])
    assert m.faces.tolist() == [[0, 1, 2]]  # type: ignore[union-attr]


def test_ply_truncated_binary(tmp_path: Path) -> None:
    p = _blender_ply(tmp_path, True)
    p.write_bytes(p.read_bytes()[:-30])
    with pytest.raises(EnvshadeError, match="malformed PLY data|more than the file"):
        read_ply(p)


# -- surface JSON ----------------------------------------------------------------------------

PATCH = {
    "degree_u": 1,
    "degree_v": 1,
    "knots_u": [0, 0, 1, 1],
    "knots_v": [0, 0, 1, 1],
    "control_points": [[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, 0]]],
}


def _doc(**changes: object) -> dict[str, object]:
    srf = {**PATCH, **changes}
    return {"surfaces": [{k: v for k, v in srf.items() if v is not None}]}


@pytest.mark.parametrize("opener", ["[", '{"a":', '[{"surfaces":'])
def test_deeply_nested_json_is_refused_without_recursion(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], opener: str
) -> None:
    p = tmp_path / "deep.json"
    p.write_text(opener * 100_000)
    with pytest.raises(EnvshadeError, match=r"deep.json: JSON nested deeper than 32 levels"):
        read_surfaces(p)
    out = tmp_path / "o.obj"
    assert "nested deeper" in cli_fails(capsys, "tessellate", str(p), "-o", str(out))
    assert not out.exists()


def test_nesting_within_the_limit_and_brackets_in_strings(tmp_path: Path) -> None:
    p = tmp_path / "ok.json"
    doc = {"format": "envshade-surfaces", **_doc()}
    p.write_text(json.dumps(doc) + "\n")
    assert len(read_surfaces(p).surfaces) == 1
    p.write_text(json.dumps({"format": "[" * 100, **_doc()}))  # brackets inside a string
    with pytest.raises(EnvshadeError, match=r"format: must be 'envshade-surfaces'"):
        read_surfaces(p)
    p.write_text("[" * 31 + "]" * 31)
    with pytest.raises(EnvshadeError, match="document: must be an object"):
        read_surfaces(p)


@pytest.mark.parametrize(
    "doc, message",
    [
        (_doc(weight=[[1, 1], [1, 1]]), "surfaces[0].weight: unknown field in a nurbs surface"),
        ({**_doc(), "version": 1, "colour": "red"}, "colour: unknown field in a document"),
        (_doc(degree_u=True), "surfaces[0].degree_u: true/false is not a number"),
        (
            _doc(control_points=[[[0, 0, 0], [0, 1, 0]], [[1, 0, 0], [1, 1, False]]]),
            "surfaces[0].control_points[1][1][2]: true/false is not a number",
        ),
        (
            _doc(control_points=[[[0, 0, 0], [0, 1e308, 0]], [[1, 0, 0], [1, 1, 0]]]),
            "surfaces[0].control_points: values must lie within ±1e+15 (index (0, 1, 1)",
        ),
        (
            _doc(weights=[[1, 1], [1, 1e-300]]),
            "surfaces[0].weights: weights must be at least 1e-12 (index (1, 1)",
        ),
        (_doc(knots_u=[0, 0, 1, 1e400]), "surfaces[0].knots_u: 1 non-finite value (first at"),
        ('{"surfaces": [{"degree_u": NaN}]}', "surfaces[0].degree_u: must be an integer"),
        ('{"surfaces": [], "version": 1' + "0" * 5000 + "}", "malformed JSON"),
        (_doc(degree_u=1.5), "surfaces[0].degree_u: must be an integer, got 1.5"),
        (_doc(knots_v=None), "surfaces[0]: missing field 'knots_v'"),
        (
            {
                "surfaces": [
                    {
                        **PATCH,
                        "trims": [[{"type": "polyline", "points": [[0, 0], [1, 1]], "closed": 1}]],
                    }
                ]
            },
            "surfaces[0].trims[0][0].closed: unknown field in a polyline",
        ),  # fmt: skip
        (
            {
                "curves": [
                    {
                        "degree": 1,
                        "knots": [0, 0, 1, 1],
                        "control_points": [[0], [1]],
                        "wieghts": [1, 1],
                    }
                ]
            },
            "curves[0].wieghts: unknown field in a nurbs curve",
        ),  # fmt: skip
    ],
)
def test_surface_json_schema_errors_name_the_json_path(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], doc: object, message: str
) -> None:
    p = tmp_path / "bad.json"
    p.write_text(doc if isinstance(doc, str) else json.dumps(doc))
    with pytest.raises(EnvshadeError) as exc:
        read_surfaces(p)
    assert str(exc.value).startswith(f"{p}: ") and message in str(exc.value), str(exc.value)
    out = tmp_path / "o.obj"
    assert message in cli_fails(capsys, "tessellate", str(p), "-o", str(out))
    assert not out.exists()


@pytest.mark.parametrize("name", ["d.obj", "d.ply", "d.json"])
def test_a_directory_is_a_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    d = tmp_path / name
    d.mkdir()
    cmd = (
        ["tessellate", str(d), "-o", str(tmp_path / "o.obj")]
        if name.endswith("json")
        else ["check", str(d)]
    )
    assert f"{d}: is a directory" in cli_fails(capsys, *cmd)


@pytest.mark.parametrize(
    "faces",
    [[[0, 1, 2], [2, 3, 0], [0, 1, 4]], [[0, 1, 2], [1, 2, 3, 4], [0, 1, 4]], [[0, 1, 2, 3]]],
)
def test_binary_ply_faces_of_one_or_several_sizes(tmp_path: Path, faces: list[list[int]]) -> None:
    """All faces of the first face's size are read in one block; a later face of another size
    falls back to face-by-face reading, with the same result."""
    from envshade.geom import Mesh
    from envshade.io.meshes import write_ply

    p = write_ply(tmp_path / "f.ply", Mesh(V, faces))
    assert [f.tolist() for f in read_ply(p).faces] == faces
