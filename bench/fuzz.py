"""Fuzz the input parsers: OBJ (+ tags), PLY ascii and binary, surface JSON, scene TOML.

Every case is a file made by a Hypothesis strategy: near-valid structure with hostile values
(NaN, huge and negative numbers, wrong counts, unknown names, garbage, truncation, deep
nesting, paths leaving the folder). A reader may accept it or raise EnvshadeError; any other
exception, or a warning (it would be a second line on stderr), is a failure, printed with its
input. Exit status 1 if there was one.

    python bench/fuzz.py                    # 10,000 cases per parser
    python bench/fuzz.py --cases 500 --parser obj --seed 3

``tests/reliability/test_fuzz.py`` runs 500 cases per parser as part of ``make test``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import struct
import sys
import tempfile
import time
import traceback
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

from envshade.errors import EnvshadeError

# -- hostile values --------------------------------------------------------------------------
# Hypothesis draws one seeded Random per case (``st.randoms(use_true_random=True)``) and the
# generators below build the file from it: a few thousand cases a minute on a busy machine,
# where one Hypothesis draw per token is ten times slower.

EDGE_FLOATS = [0.0, -0.0, 1.0, -1.0, 0.5, 1e308, -1e308, 1e-300, 5e-324, 1e15, 2.0**53]
EDGE_FLOATS += [math.nan, math.inf, -math.inf]
JUNK = (
    "x 1.2.3 --1 1e 0x10 1_0 nan inf \u00e9 \x00 / // # 1/ /1 1// 1/2/3/4 \\ \ufffd 1e400".split()
)
JUNK += ["", "9" * 30, "-" + "9" * 30]


def rfloat(r: random.Random) -> float:
    k = r.random()
    if k < 0.6:
        return round(r.uniform(-2, 2), r.randint(0, 6))
    if k < 0.85:
        return r.choice(EDGE_FLOATS)
    return struct.unpack("<d", r.getrandbits(64).to_bytes(8, "little"))[0]


def rint(r: random.Random, lo: int = -3, hi: int = 8) -> int:
    k = r.random()
    if k < 0.8:
        return r.randint(lo, hi)
    return r.choice([0, -1, 2**31, -(2**31) - 1, 2**63, 2**70, -(2**70)])


def rtoken(r: random.Random) -> str:
    k = r.random()
    if k < 0.6:
        return repr(rfloat(r))
    if k < 0.8:
        return str(rint(r))
    return r.choice(JUNK)


def maybe(r: random.Random, p: float) -> bool:
    return r.random() < p


# -- OBJ -------------------------------------------------------------------------------------


def gen_obj(r: random.Random) -> str:
    bad = r.choice([0.0, 0.0, 0.02, 0.1, 0.3])  # how hostile this case is
    nv, nt, nn = r.randint(0, 8), r.randint(0, 4), r.randint(0, 3)

    def nums(n: int) -> str:
        return " ".join(
            rtoken(r) if maybe(r, bad) else repr(round(r.uniform(-1, 1), 3)) for _ in range(n)
        )

    lines = [
        f"v {nums(r.choice([3, 3, 3, 4, 6]) if not maybe(r, bad) else r.randint(0, 8))}"
        for _ in range(nv)
    ]
    lines += [f"vt {nums(r.choice([2, 2, 1, 3]))}" for _ in range(nt)]
    lines += [f"vn {nums(3 if not maybe(r, bad) else r.randint(0, 5))}" for _ in range(nn)]

    def index(n: int) -> str:
        if maybe(r, bad) or n == 0:
            return r.choice([str(rint(r)), r.choice(JUNK), "0", str(n + 1)])
        i = r.randint(1, n)
        return str(i if maybe(r, 0.7) else i - n - 1)  # relative: -1 is the last

    for _ in range(r.randint(0, 6)):
        form = r.randint(0, 3)
        corners = []
        for _ in range(r.choice([3, 3, 4, 5]) if not maybe(r, bad) else r.randint(0, 7)):
            v, t, n = index(nv), index(nt), index(nn)
            corners.append([v, f"{v}/{t}", f"{v}//{n}", f"{v}/{t}/{n}"][form])
        lines.append("f " + " ".join(corners))
    extras = [
        "o obj",
        "g a b",
        "s 1",
        "s off",
        "usemtl m",
        "mtllib m.mtl",
        "# comment",
        "l 1 2",
        "t crease 2/1/0 0 1 2.0",
        "t corner 1/1/0 0 3",
        "t interpolateboundary 1/0/0 1",
    ]
    hostile = [
        "t interpolateboundary 1/0/0 0",
        "t hole 1/0/0 0",
        "t crease 2/1/0 0 99 1",
        "t crease 2/1/0 0 1 nan",
        "t corner 1/1/1 0 1 x",
        "t crease",
        "curv 0 1 1 2",
        "vp 0.5",
        "bogus 1 2",
        "t x 1/0/0 1",
        "t crease 9/9/9",
    ]
    for _ in range(r.randint(0, 3)):
        lines.insert(r.randint(0, len(lines)), r.choice(hostile if maybe(r, bad) else extras))
    if maybe(r, bad):
        r.shuffle(lines)
    return r.choice(["\n", "\r\n"]).join(lines) + r.choice(["", "\n"])


def fuzz_obj(case: str, folder: Path) -> None:
    from envshade.io.meshes import read_obj, read_obj_tags

    p = folder / "case.obj"
    p.write_text(case, encoding="utf-8", errors="surrogatepass")
    read_obj(p)
    read_obj_tags(p)


# -- PLY -------------------------------------------------------------------------------------

PLY_TYPES = {
    "float": "f4",
    "double": "f8",
    "uchar": "u1",
    "char": "i1",
    "short": "i2",
    "ushort": "u2",
    "int": "i4",
    "uint": "u4",
    "float32": "f4",
    "int32": "i4",
    "uint8": "u1",
}
EXTRA_VERTEX = ["nx", "ny", "nz", "s", "t", "u", "v", "red", "green", "blue", "alpha", "quality"]


def _value_text(r: random.Random, np_type: str, bad: float) -> str:
    if maybe(r, bad):
        return rtoken(r)
    if np_type[0] == "f":
        return repr(round(r.uniform(-1, 1), 4))
    return str(r.randint(0, 3))


def _pack(values: list[Any], types: list[str], order: str) -> bytes:
    import numpy as np

    out = b""
    with np.errstate(all="ignore"):
        for v, t in zip(values, types, strict=True):
            dt = np.dtype(t).newbyteorder(order)
            try:
                out += np.array([v]).astype(dt).tobytes()
            except (OverflowError, ValueError):
                out += np.zeros(1, dt).tobytes()
    return out


def gen_ply(r: random.Random, binary: bool) -> bytes:
    bad = r.choice([0.0, 0.0, 0.02, 0.1, 0.3])
    nv, nf = r.randint(0, 6), r.randint(0, 5)
    props = ["x", "y", "z"] if not maybe(r, bad) else r.sample(["x", "y", "z"], r.randint(0, 3))
    props += r.sample(EXTRA_VERTEX, r.randint(0, 4))
    if maybe(r, 0.3):
        r.shuffle(props)
    types = [
        r.choice(["float", "double", "float32"])
        if p in "xyz" or p[0] == "n"
        else r.choice(list(PLY_TYPES))
        for p in props
    ]
    fname = r.choice(["vertex_indices", "vertex_index"] if not maybe(r, bad) else ["corners"])
    ltype = r.choice(["uchar", "uint8", "int", "uint"] if not maybe(r, bad) else ["float", "char"])
    itype = r.choice(["int", "uint", "int32"] if not maybe(r, bad) else ["float", "uchar", "short"])
    order = r.choice(["<", ">"])
    fmt = {"<": "binary_little_endian", ">": "binary_big_endian"}[order] if binary else "ascii"
    head = ["ply", f"format {fmt} 1.0", "comment fuzz"]
    head += [f"element vertex {nv if not maybe(r, bad) else rint(r, 0, 40)}"]
    head += [f"property {t} {p}" for t, p in zip(types, props, strict=True)]
    has_faces = not maybe(r, max(bad, 0.05))
    if has_faces:
        head += [f"element face {nf if not maybe(r, bad) else rint(r, 0, 40)}"]
        head += [f"property list {ltype} {itype} {fname}"]
        if maybe(r, 0.3):
            head += ["property float area"]
    if maybe(r, 0.3):
        head += ["element edge 1", "property int vertex1", "property int vertex2"]
    if maybe(r, bad):
        head.insert(r.randint(0, len(head)), r.choice(JUNK + ["element", "property list", "end"]))
    data = ("\n".join(head) + "\nend_header\n").encode("utf-8", "surrogatepass")
    vt = [PLY_TYPES[t] for t in types]
    face_rows = []
    for _ in range(nf):
        k = r.choice([3, 3, 4]) if not maybe(r, bad) else r.randint(0, 6)
        ids = [r.randint(0, max(nv - 1, 0)) if not maybe(r, bad) else rint(r) for _ in range(k)]
        face_rows.append(ids)
    if binary:
        for _ in range(nv):
            data += _pack([rfloat(r) if maybe(r, bad) else r.uniform(-1, 1) for _ in vt], vt, order)
        lt, it = PLY_TYPES.get(ltype, "u1"), PLY_TYPES.get(itype, "i4")
        for ids in face_rows if has_faces else []:
            data += _pack([len(ids), *ids], [lt] + [it] * len(ids), order)
            if "property float area" in head:
                data += _pack([1.0], ["f4"], order)
        if "element edge 1" in head:
            data += _pack([0, 1], ["i4", "i4"], order)
        if maybe(r, bad):
            data += r.randbytes(r.randint(0, 40))
    else:
        rows = [" ".join(_value_text(r, t, bad) for t in vt) for _ in range(nv)]
        for ids in face_rows if has_faces else []:
            rows.append(
                " ".join(map(str, [len(ids), *ids])) + (" 1.0" if "area" in head[-1] else "")
            )
        if "element edge 1" in head:
            rows.append("0 1")
        data += ("\n".join(rows) + "\n").encode()
    if maybe(r, bad):
        cut = r.randint(0, len(data))
        data = data[:cut] + r.randbytes(r.randint(0, 4)) + data[cut + 1 :]
    return data


def fuzz_ply(case: bytes, folder: Path) -> None:
    from envshade.io.meshes import read_ply

    p = folder / "case.ply"
    p.write_bytes(case)
    read_ply(p)


# -- surface JSON ----------------------------------------------------------------------------

PATCH: dict[str, Any] = {
    "type": "nurbs",
    "degree_u": 1,
    "degree_v": 2,
    "knots_u": [0, 0, 1, 1],
    "knots_v": [0, 0, 0, 1, 1, 1],
    "control_points": [[[0, 0, 0], [0, 1, 0], [0, 2, 0]], [[1, 0, 0], [1, 1, 1], [1, 2, 0]]],
    "weights": [[1, 1, 1], [1, 0.5, 1]],
    "trims": [[{"type": "polyline", "points": [[0.1, 0.1], [0.9, 0.1], [0.5, 0.9], [0.1, 0.1]]}]],
}
CURVE: dict[str, Any] = {
    "degree": 2,
    "knots": [0, 0, 0, 1, 1, 1],
    "control_points": [[0, 0, 0], [1, 1, 0], [2, 0, 0]],
}
KEYS = "type degree degree_u knots knots_u control_points weights trims points surfaces".split()
KEYS += ["curves", "format", "version", "name", ""]


def rjson(r: random.Random, depth: int = 0) -> Any:
    k = r.random()
    if depth > 3 or k < 0.5:
        return r.choice(
            [
                None,
                True,
                False,
                rfloat(r),
                rint(r),
                r.choice(KEYS),
                r.choice(JUNK),
                "nurbs",
                "bezier",
                "polyline",
            ]
        )
    if k < 0.8:
        return [rjson(r, depth + 1) for _ in range(r.randint(0, 4))]
    return {r.choice(KEYS): rjson(r, depth + 1) for _ in range(r.randint(0, 3))}


def _slots(doc: Any) -> list[tuple[Any, Any]]:
    """Every (container, key) in a document."""
    out = []
    items = (
        doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    )
    for k, v in items:
        out.append((doc, k))
        out += _slots(v)
    return out


def gen_surface_json(r: random.Random) -> str:
    kind = r.random()
    if kind < 0.03:
        return "".join(r.choice('[]{}",:0123456789.eE-truefalsn ') for _ in range(r.randint(0, 40)))
    if kind < 0.06:
        return r.choice(["[", '{"a":', '[{"surfaces":']) * r.choice([31, 32, 33, 1000, 100_000])
    srf = json.loads(json.dumps(PATCH))
    if maybe(r, 0.3):
        srf = {"type": "bezier", "control_points": srf["control_points"]}
    doc: dict[str, Any] = {"format": "envshade-surfaces", "version": 1, "surfaces": [srf]}
    if maybe(r, 0.4):
        doc["curves"] = [json.loads(json.dumps(CURVE))]
    for _ in range(r.choice([0, 1, 1, 2, 3])):
        parent, key = r.choice(_slots(doc))
        op = r.random()
        if op < 0.2 and isinstance(parent, dict):
            del parent[key]
        elif op < 0.3 and isinstance(parent, dict):
            parent[r.choice(KEYS)] = rjson(r)
        elif op < 0.6 and isinstance(parent[key], (int, float)):
            parent[key] = rfloat(r) if maybe(r, 0.7) else rint(r)
        else:
            parent[key] = rjson(r)
    text = json.dumps(doc, allow_nan=True)
    if maybe(r, 0.05):
        cut = r.randint(0, len(text))
        text = text[:cut] + r.choice(JUNK) + text[cut + 1 :]
    return text


def fuzz_surface_json(case: str, folder: Path) -> None:
    from envshade.io.surface_json import read_surfaces

    p = folder / "case.json"
    p.write_text(case, encoding="utf-8", errors="surrogatepass")
    read_surfaces(p)


# -- scene TOML ------------------------------------------------------------------------------

SCENE_NAMES = {
    "environment": ["map", "map", "layout", "exposure"],
    "camera": ["azimuth", "elevation", "distance", "fov", "target", "zoom"],
    "object": ["shader", "name", "translate", "rotate", "scale", "colour"],
    "params": "tint dynamic cube_size albedo roughness outline diffuse_ramp light lights "
    "ramp_filter shine ior fresnel edges".split(),
}
STRINGS = (
    "teapot sphere tri.obj ../tri.obj /etc/passwd studio sky mirror toon pbr lights glass "
    "#ff8800 red 0,1,0 env ramp.png ../ramp.png missing.obj linear 0:red,1:blue "
    "sub/../tri.obj link.obj loop.obj tri.ply ."
).split() + [""]


def rtoml(r: random.Random, depth: int = 0) -> str:
    k = r.random()
    if k < 0.35:
        v = rfloat(r)
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if k < 0.55:
        return str(max(min(rint(r), 2**63 - 1), -(2**63)))
    if k < 0.65:
        return r.choice(["true", "false"])
    if k < 0.85 or depth:
        return json.dumps(r.choice(STRINGS))
    return "[" + ", ".join(rtoml(r, 1) for _ in range(r.choice([0, 1, 2, 3, 3, 3, 4]))) + "]"


def _valid_scene_values(r: random.Random) -> dict[str, Any]:
    def vec(lo: float, hi: float) -> str:
        return "[" + ", ".join(repr(round(r.uniform(lo, hi), 3)) for _ in range(3)) + "]"

    return {
        "map": json.dumps(r.choice(["studio", "sky"])),
        "azimuth": repr(round(r.uniform(-360, 360), 2)),
        "elevation": repr(round(r.uniform(-90, 90), 2)),
        "distance": repr(round(r.uniform(0.5, 20), 2)),
        "fov": repr(round(r.uniform(5, 120), 2)),
        "target": vec(-2, 2),
        "translate": vec(-3, 3),
        "rotate": vec(-180, 180),
        "scale": r.choice([repr(round(r.uniform(0.1, 3), 2)), vec(0.1, 3)]),
        "name": json.dumps(r.choice(["a", "pot", ""])),
    }


#: shader -> (parameter, valid TOML value) pairs
SCENE_PARAMS = {
    "mirror": [("tint", "[1.0, 0.9, 0.8]"), ("dynamic", "1"), ("cube_size", "16"), ("f0", "0.1")],
    "glass": [("ior", "1.33"), ("dispersion", "0.01"), ("dynamic", "0")],
    "pbr": [("roughness", "0.4"), ("metalness", "0"), ("albedo", '"#ff8800"')],
    "toon": [("outline", "1.5"), ("diffuse_ramp", '"ramp.png"'), ("light", '"0,1,0"')],
    "diffuse": [("albedo", "0.5")],
}


def gen_scene(r: random.Random) -> str:
    if maybe(r, 0.03):
        return "".join(r.choice('[]{}"=.\n abc0123') for _ in range(r.randint(0, 50)))
    bad = r.choice([0.0, 0.0, 0.0, 0.05, 0.2, 0.5])
    good = _valid_scene_values(r)

    def line(key: str) -> str:
        return f"{key} = {rtoml(r) if maybe(r, bad) or key not in good else good[key]}"

    def keys(names: list[str]) -> list[str]:
        names = [n for n in names if maybe(r, 0.6)]
        return names + ([r.choice(["x", "zoom", "layout", "colour"])] if maybe(r, bad) else [])

    out = []
    if maybe(r, 0.5):
        out += ["[environment]"] + [line(k) for k in keys(["map"])]
    if maybe(r, 0.5):
        out += ["[camera]"] + [
            line(k) for k in keys(["azimuth", "elevation", "distance", "fov", "target"])
        ]
    for _ in range(r.choice([0, 1, 1, 1, 2]) if maybe(r, bad) else r.choice([1, 1, 2])):
        shader = r.choice(list(SCENE_PARAMS))
        model = r.choice(STRINGS) if maybe(r, bad) else r.choice(["teapot", "sphere", "tri.obj"])
        out += ["[[object]]", f"model = {json.dumps(model)}", f'shader = "{shader}"']
        out += [line(k) for k in keys(["translate", "rotate", "scale", "name"])]
        if maybe(r, 0.5):
            out.append("[object.params]")
            for k, v in SCENE_PARAMS[shader]:
                if maybe(r, 0.5):
                    out.append(f"{k} = {rtoml(r) if maybe(r, bad) else v}")
            if maybe(r, bad):
                out.append(f"{r.choice(SCENE_NAMES['params'])} = {rtoml(r)}")
    if maybe(r, bad * 0.3):
        out.insert(r.randint(0, len(out)), f"{r.choice(['x', 'fov', 'map'])} = {rtoml(r)}")
    return "\n".join(out) + "\n"


def fuzz_scene(case: str, folder: Path) -> None:
    from envshade.render.scene import load_scene

    scene_dir = folder / "scene"
    if not scene_dir.exists():
        import numpy as np
        from PIL import Image

        scene_dir.mkdir()
        (folder / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        (scene_dir / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        (scene_dir / "tri.ply").write_bytes(b"ply\nformat ascii 1.0\nend_header\n")
        (scene_dir / "link.obj").symlink_to(folder / "tri.obj")
        (scene_dir / "loop.obj").symlink_to(scene_dir / "loop.obj")
        Image.fromarray(np.full((1, 4, 3), 90, np.uint8)).save(scene_dir / "ramp.png")
        Image.fromarray(np.full((1, 4, 3), 90, np.uint8)).save(folder / "ramp.png")
    p = scene_dir / "case.toml"
    p.write_text(case, encoding="utf-8", errors="surrogatepass")
    load_scene(p, detail=2)


# -- the driver ------------------------------------------------------------------------------

PARSERS: dict[str, tuple[Callable[[random.Random], Any], Callable[[Any, Path], None]]] = {
    "obj": (gen_obj, fuzz_obj),
    "ply-ascii": (lambda r: gen_ply(r, False), fuzz_ply),
    "ply-binary": (lambda r: gen_ply(r, True), fuzz_ply),
    "surface-json": (gen_surface_json, fuzz_surface_json),
    "scene-toml": (gen_scene, fuzz_scene),
}


@dataclass
class Result:
    """What one parser did with the cases: accepted, refused (EnvshadeError), failed."""

    parser: str
    cases: int = 0
    accepted: int = 0
    refused: int = 0
    failures: list[tuple[str, str]] = field(default_factory=list)
    seconds: float = 0.0


def fuzz(parser: str, cases: int, seed_value: int = 0) -> Result:
    """Run ``cases`` generated inputs through one parser; failures are collected, not raised."""
    make, check = PARSERS[parser]
    res = Result(parser)
    t0 = time.perf_counter()
    shm = Path("/dev/shm")  # a memory file system where there is one: the cases are tiny files
    where = str(shm) if shm.is_dir() and os.access(shm, os.W_OK) else None
    with tempfile.TemporaryDirectory(prefix="envshade-fuzz-", dir=where) as tmp:
        folder = Path(tmp)

        @seed(seed_value)
        @settings(
            max_examples=cases,
            deadline=None,
            database=None,
            phases=[Phase.generate],
            suppress_health_check=list(HealthCheck),
        )
        @given(st.randoms(use_true_random=True).map(make))
        def one(case: Any) -> None:
            res.cases += 1
            try:
                with warnings.catch_warnings():  # a warning on stderr is a failure too
                    warnings.simplefilter("error")
                    check(case, folder)
                res.accepted += 1
            except EnvshadeError:
                res.refused += 1
            except Exception:  # the failures this script looks for
                res.failures.append((repr(case)[:400], traceback.format_exc(limit=-3)))

        one()
    res.seconds = time.perf_counter() - t0
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=10_000, help="cases per parser")
    ap.add_argument("--parser", choices=list(PARSERS), action="append", help="default: all")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    bad = 0
    print(f"{'parser':14s} {'cases':>7s} {'accepted':>9s} {'refused':>8s} {'other':>6s} {'s':>7s}")
    for name in args.parser or list(PARSERS):
        r = fuzz(name, args.cases, args.seed)
        bad += len(r.failures)
        print(
            f"{name:14s} {r.cases:7d} {r.accepted:9d} {r.refused:8d} {len(r.failures):6d} "
            f"{r.seconds:7.1f}",
            flush=True,
        )
        for case, tb in r.failures[:3]:
            print(f"  input: {case}\n  {tb.strip().splitlines()[-1]}\n{tb}", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
