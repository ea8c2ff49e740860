"""Subdivision speed: envshade vs pyopensubdiv, trimesh and pymeshlab, in one run.

Catmull-Clark 3 levels on a 32x32 torus (1,024 quads -> 65,536) and Loop 3 levels on the same
torus triangulated (2,048 -> 131,072 triangles), topology included; then re-applying the
stencils to moved control points. Best of several runs, wall-clock seconds.
Run: .venv/bin/python bench/subdiv.py
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from envshade.geom import Mesh, shapes
from envshade.subdiv import build_stencils, subdivide


def torus(nu: int = 32, nv: int = 32, big: float = 1.0, small: float = 0.35) -> Mesh:
    """The benchmark's quad torus (envshade.geom.torus without normals)."""
    m = shapes.torus(big, small, nu, nv)
    return Mesh(m.vertices, m.faces)


def best(fn: Callable[[], object], repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    quad = torus()
    tri = quad.triangulate()
    rows: list[tuple[str, str, float, int]] = []

    def add(task: str, who: str, fn: Callable[[], object], faces: Callable[[], int]) -> None:
        try:
            t = best(fn, 5 if who.startswith("envshade") else 3)
            rows.append((task, who, t, faces()))
        except Exception as exc:  # a peer that is missing or fails is reported, not fatal
            rows.append((task, f"{who} (failed: {type(exc).__name__}: {exc})", float("nan"), 0))

    cc_faces = lambda: subdivide(quad, "catmull-clark", 3).n_faces  # noqa: E731
    add("Catmull-Clark x3", "envshade", lambda: subdivide(quad, "catmull-clark", 3), cc_faces)
    lp_faces = lambda: subdivide(tri, "loop", 3).n_faces  # noqa: E731
    add("Loop x3", "envshade", lambda: subdivide(tri, "loop", 3), lp_faces)

    cc_table = build_stencils(quad, "catmull-clark", 3)
    lp_table = build_stencils(tri, "loop", 3)
    rng = np.random.default_rng(0)
    moved_q = quad.vertices + rng.normal(scale=0.01, size=quad.vertices.shape)
    moved_t = tri.vertices + rng.normal(scale=0.01, size=tri.vertices.shape)
    n_cc = cc_table.final.topo.n_faces
    n_lp = lp_table.final.topo.n_faces
    add("CC reapply", "envshade (per level)", lambda: cc_table.apply(moved_q), lambda: n_cc)
    comp_cc = cc_table.composed()
    add("CC reapply", "envshade (composed)", lambda: comp_cc @ moved_q, lambda: n_cc)
    add("Loop reapply", "envshade (per level)", lambda: lp_table.apply(moved_t), lambda: n_lp)
    comp_lp = lp_table.composed()
    add("Loop reapply", "envshade (composed)", lambda: comp_lp @ moved_t, lambda: n_lp)

    # pyopensubdiv (OpenSubdiv's Far refiner through ctypes, float32).
    def osd() -> int:
        from pyOpenSubdiv.pysubdivision import pysubdivide

        faces = quad.faces.tolist()
        r = pysubdivide(
            3, quad.vertices.tolist(), faces, quad.face_indices.tolist(), quad.face_sizes.tolist()
        )
        return len(r["faces"])

    add("Catmull-Clark x3", "pyopensubdiv", osd, osd)

    def tm() -> int:
        import trimesh

        v, f = trimesh.remesh.subdivide_loop(tri.vertices, tri.faces, iterations=3)
        return len(f)

    add("Loop x3", "trimesh", tm, tm)

    def pml(kind: str) -> Callable[[], int]:
        def run() -> int:
            import pymeshlab

            ms = pymeshlab.MeshSet()
            if kind == "cc":
                # MeshLab keeps polygons as triangles with faux edges: pair them back to quads.
                ms.add_mesh(pymeshlab.Mesh(vertex_matrix=tri.vertices, face_matrix=tri.faces))
                ms.meshing_tri_to_quad_by_smart_triangle_pairing()
                ms.meshing_surface_subdivision_catmull_clark(iterations=3)
            else:
                ms.add_mesh(pymeshlab.Mesh(vertex_matrix=tri.vertices, face_matrix=tri.faces))
                ms.meshing_surface_subdivision_loop(
                    iterations=3, threshold=pymeshlab.PercentageValue(0)
                )
            return int(ms.current_mesh().face_number())

        return run

    add("Catmull-Clark x3", "pymeshlab", pml("cc"), pml("cc"))
    add("Loop x3", "pymeshlab", pml("loop"), pml("loop"))

    print_accuracy(quad, tri)
    ref = {task: t for task, who, t, _ in rows if who == "envshade"}
    ref["CC reapply"] = ref.get("Catmull-Clark x3", float("nan"))
    print("| task | implementation | seconds | faces | vs envshade |")
    print("| --- | --- | --- | --- | --- |")
    for task, who, t, nf in rows:
        base = ref.get(task)
        ratio = f"{t / base:.1f}x" if base and who != "envshade" and "reapply" not in task else ""
        print(f"| {task} | {who} | {t:.4f} | {nf} | {ratio} |")


def print_accuracy(quad: Mesh, tri: Mesh) -> None:
    """Distance of each peer's refined points to envshade's (matched as point sets)."""
    from scipy.spatial import cKDTree

    ours_cc = subdivide(quad, "catmull-clark", 3).vertices
    ours_lp = subdivide(tri, "loop", 3).vertices
    out = []
    try:
        from pyOpenSubdiv.pysubdivision import pysubdivide

        r = pysubdivide(
            3,
            quad.vertices.tolist(),
            quad.faces.tolist(),
            quad.face_indices.tolist(),
            quad.face_sizes.tolist(),
        )
        d = np.abs(ours_cc - np.asarray(r["vertices"])).max()
        same = np.array_equal(subdivide(quad, "catmull-clark", 3).faces, np.asarray(r["faces"]))
        out.append(
            f"pyopensubdiv CC max difference {d:.2e} in the same vertex order "
            f"(float32 output), identical faces: {same}"
        )
    except Exception as exc:
        out.append(f"pyopensubdiv: {exc}")
    try:
        import trimesh

        v, _ = trimesh.remesh.subdivide_loop(tri.vertices, tri.faces, iterations=3)
        d, _ = cKDTree(ours_lp).query(v)
        out.append(f"trimesh Loop max point distance {d.max():.2e}")
    except Exception as exc:
        out.append(f"trimesh: {exc}")
    for line in out:
        print(line)


if __name__ == "__main__":
    main()
