"""Frame times of ``envshade.render`` per shader at 1920x1080 on a ~100k-triangle teapot.

Peers, in the same run and on the same driver (Mesa llvmpipe here):
* floor: a minimal hand-written moderngl program drawing the same triangles with a bare
  per-pixel cube-reflection shader, then a full-screen skybox pass, into an RGBA float
  framebuffer (MSAA as ours), with an RGB float read-back: issue 14's "same work" for
  ``envshade.render(mesh, env, "mirror")``; the goal is <= 1.15x at 1080p, MSAA 0 and 4;
* pyrender (PyOpenGL, PYOPENGL_PLATFORM=egl) drawing the same mesh with one directional
  light (its default 4x MSAA offscreen pipeline, colour + depth readback), compared with our
  ``lights`` shader with one light. pyrender runs in a worker process (its own EGL context)
  that renders one frame per request, so its frames interleave with ours.

Usage: python bench/render.py [--frames N] [--size WxH] [--n TEAPOT_N]
Every time is the median over N frames after one warm-up frame, readback included.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import envshade
from envshade.geom import teapot, uv_sphere
from envshade.io import load_env
from envshade.render import Scene, get_renderer, orbit_camera, transform_matrix
from envshade.render.gl import get_context

CAMERA = orbit_camera(np.radians(25.0), np.radians(18.0), 8.0, target=(0.0, 1.45, 0.0))

SHADERS = Path(__file__).with_name("shaders")
FLOOR_VERT = (SHADERS / "floor.vert.glsl").read_text()
FLOOR_FRAG = (SHADERS / "floor.frag.glsl").read_text()
SKY_VERT = (SHADERS / "floor_sky.vert.glsl").read_text()
SKY_FRAG = (SHADERS / "floor_sky.frag.glsl").read_text()


def race(contenders: dict[str, Any], frames: int) -> dict[str, float]:
    """Median wall and CPU ms per contender. Frames are interleaved round-robin, so load on
    the shared machine hits every contender alike; CPU time (all threads of the process, where
    llvmpipe rasterises) does not grow with other jobs' load, so its ratios are the robust
    ones. A contender may return its own CPU seconds (the pyrender worker). Each gets one
    warm-up frame (uploads, compiling)."""
    for fn in contenders.values():
        fn()
    wall: dict[str, list[float]] = {k: [] for k in contenders}
    cpu: dict[str, list[float]] = {k: [] for k in contenders}
    for _ in range(frames):
        for k, fn in contenders.items():
            t0, c0 = time.perf_counter(), time.process_time()
            r = fn()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(r if isinstance(r, float) else time.process_time() - c0)
    out = {k: float(np.median(v)) * 1000.0 for k, v in wall.items()}
    out.update({f"{k} (cpu)": float(np.median(v)) * 1000.0 for k, v in cpu.items()})
    return out


def floor_program(mesh: Any, env: Any, size: tuple[int, int], msaa: int, sky: bool = False) -> Any:
    """The minimal moderngl program: one VAO, one cube texture, one float FBO, readback;
    with ``sky``, a full-screen skybox pass after the mesh (depth test <=)."""
    import moderngl

    ctx = get_context()
    prog = ctx.program(vertex_shader=FLOOR_VERT, fragment_shader=FLOOR_FRAG)
    sky_prog = ctx.program(vertex_shader=SKY_VERT, fragment_shader=SKY_FRAG)
    sky_vao = ctx.vertex_array(sky_prog, [])
    m = mesh.with_normals()
    vbo = ctx.buffer(np.hstack([m.vertices, m.normals]).astype("f4").tobytes())
    ibo = ctx.buffer(m.triangles().astype("i4").tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f", "p", "n")], ibo)
    cube = env.to_cube(256)
    tex = ctx.texture_cube((256, 256), 3, cube.data.astype("f4").tobytes(), dtype="f4")
    tex.build_mipmaps()
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    col = ctx.renderbuffer(size, 4, samples=msaa, dtype="f4")
    dep = ctx.depth_renderbuffer(size, samples=msaa)
    fbo = ctx.framebuffer([col], dep)
    res = ctx.framebuffer([ctx.renderbuffer(size, 4, dtype="f4")]) if msaa else fbo
    w, h = size
    mvp = CAMERA.projection(w / h) @ CAMERA.view()
    prog["mvp"].write(np.ascontiguousarray(mvp.T, "f4").tobytes())
    prog["eye"].value = tuple(float(x) for x in CAMERA.eye)
    prog["env"].value = 0
    rot = CAMERA.view().copy()
    rot[:3, 3] = 0.0
    inv = np.linalg.inv(CAMERA.projection(w / h) @ rot)
    sky_prog["inv_vp"].write(np.ascontiguousarray(inv.T, "f4").tobytes())
    sky_prog["env"].value = 0

    def frame() -> np.ndarray:
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        tex.use(0)
        vao.render()
        if sky:
            ctx.depth_func = "<="
            sky_vao.render(vertices=3)
            ctx.depth_func = "<"
        ctx.disable(moderngl.DEPTH_TEST)
        if msaa:
            ctx.copy_framebuffer(res, fbo)
        return np.frombuffer(res.read(components=3, dtype="f4"), np.float32).reshape(h, w, 3)

    return frame


PYRENDER_SCRIPT = r"""
import json, sys, time
import numpy as np, pyrender, trimesh
from envshade.geom import teapot
n, w, h, frames = (int(x) for x in sys.argv[1:5])
eye = np.array(json.loads(sys.argv[5])); view = np.array(json.loads(sys.argv[6]))
m = teapot(n)
tm = trimesh.Trimesh(m.vertices, m.triangles(), vertex_normals=m.vertex_normals(), process=False)
scene = pyrender.Scene(ambient_light=[0, 0, 0], bg_color=[0, 0, 0, 1])
mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=[0.8, 0.8, 0.8, 1.0], metallicFactor=0.0,
                                         roughnessFactor=1.0)
scene.add(pyrender.Mesh.from_trimesh(tm, material=mat, smooth=True))
light = np.eye(4); light[:3, 2] = np.array([0.3, 0.8, 0.5]) / np.linalg.norm([0.3, 0.8, 0.5])
light[:3, 0] = np.cross([0, 1, 0], light[:3, 2]); light[:3, 0] /= np.linalg.norm(light[:3, 0])
light[:3, 1] = np.cross(light[:3, 2], light[:3, 0])
scene.add(pyrender.DirectionalLight(color=[1, 1, 1], intensity=3.0), pose=light)
cam = np.linalg.inv(view)
scene.add(pyrender.PerspectiveCamera(yfov=np.radians(40.0), aspectRatio=w / h), pose=cam)
r = pyrender.OffscreenRenderer(w, h)
print("ready", flush=True)
for line in sys.stdin:  # one frame per request, so the caller can interleave us with others
    c0 = time.process_time()
    c, d = r.render(scene)
    print(f"{time.process_time() - c0:.6f}", flush=True)
"""


class PyrenderWorker:
    """pyrender in its own process (own EGL context); ``frame()`` renders one frame there."""

    def __init__(self, n: int, size: tuple[int, int]) -> None:
        env = dict(os.environ, PYOPENGL_PLATFORM="egl")
        args = [
            sys.executable,
            "-c",
            PYRENDER_SCRIPT,
            str(n),
            str(size[0]),
            str(size[1]),
            "0",
            json.dumps(list(CAMERA.eye)),
            json.dumps(CAMERA.view().tolist()),
        ]
        self.proc = subprocess.Popen(
            args,
            env=env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline().strip()
        if line != "ready":
            err = self.proc.stderr.read() if self.proc.stderr else ""
            raise RuntimeError((err.strip().splitlines() or ["pyrender failed"])[-1])

    def frame(self) -> float:
        """One frame; returns the worker's CPU seconds for it."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write("f\n")
        self.proc.stdin.flush()
        return float(self.proc.stdout.readline())

    def close(self) -> None:
        if self.proc.stdin is not None:
            self.proc.stdin.close()
        self.proc.wait(timeout=60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--n", type=int, default=40, help="teapot(n): 64 n^2 triangles")
    a = ap.parse_args()
    size = tuple(int(x) for x in a.size.split("x"))
    assert len(size) == 2
    mesh = teapot(a.n)
    env = load_env()
    ntri = len(mesh.triangles())
    ctx = get_context()
    print(f"# {ctx.info['GL_RENDERER']}; {size[0]}x{size[1]}; teapot({a.n}) = {ntri} triangles")
    print(f"# median of {a.frames} interleaved frames after a warm-up, readback included")
    print("| what | wall ms, MSAA 0 / 4 | wall vs floor | CPU ms, MSAA 0 / 4 | CPU vs floor |")
    print("|---|---:|---:|---:|---:|")
    cases: list[tuple[str, Any]] = [
        ("floor: minimal moderngl cube reflection + skybox", "floor_sky"),
        ("envshade.render mirror + skybox", ("mirror", None, True)),
        ("turntable: mirror + skybox, a new camera each frame", "orbit"),
        ("floor without the skybox", None),
        ("envshade.render mirror", ("mirror", None, False)),
        ("envshade.render glass", ("glass", None, False)),
        ("envshade.render glass, two interfaces", ("glass", {"interfaces": 2}, False)),
        ("envshade.render bubble", ("bubble", None, False)),
        ("envshade.render diffuse", ("diffuse", None, False)),
        ("envshade.render sh", ("sh", None, False)),
        ("envshade.render lights (1 light)", ("lights", {"lights": 1}, False)),
        ("envshade.render lights (16 lights)", ("lights", {"lights": 16}, False)),
        ("envshade.render pbr", ("pbr", None, False)),
        ("envshade.render toon (no outlines)", ("toon", {"outline": 0, "edges": 0}, False)),
        ("envshade.render toon (default: + hull outline)", ("toon", None, False)),
        ("envshade.render toon + hull outline + screen edges", ("toon", {"edges": 1}, False)),
        ("dynamic cube map (mirror teapot + sphere, 6 x 256^2)", "dynamic"),
    ]
    scene = Scene(env=env)
    scene.add(mesh, "mirror", {"dynamic": 1, "cube_size": 256})
    scene.add(
        uv_sphere(1.0, 48, 96), "sh", {"albedo": (0.9, 0.1, 0.1)}, transform_matrix((3.2, 1.2, 0.6))
    )
    results: dict[int, dict[str, float]] = {}
    try:
        worker: PyrenderWorker | None = PyrenderWorker(a.n, size)
        why = ""
    except Exception as exc:  # pyrender missing or no EGL: report why, keep the rest
        worker, why = None, str(exc)
    for s in (0, 4):
        contenders: dict[str, Any] = {}
        if s == 4 and worker is not None:
            contenders["pyrender"] = worker.frame
        orbit = iter(range(1 << 30))
        for name, spec in cases:
            if spec is None or spec == "floor_sky":
                contenders[name] = floor_program(mesh, env, size, s, sky=spec == "floor_sky")
            elif spec == "orbit":
                contenders[name] = lambda s=s, orbit=orbit: envshade.render(
                    mesh, env, "mirror", size, (25.0 + 10.0 * next(orbit), 18.0), s
                )
            elif spec == "dynamic":
                contenders[name] = lambda s=s: get_renderer(size, s).render(
                    scene, env, CAMERA, background=False
                )
            else:
                sh, p, bg = spec
                contenders[name] = lambda s=s, sh=sh, p=p, bg=bg: envshade.render(
                    mesh, env, sh, size, CAMERA, s, background=bg, params=p
                )
        results[s] = race(contenders, a.frames)
    f = cases[0][0]
    floor = {s: results[s][f] for s in (0, 4)}
    fcpu = {s: results[s][f + " (cpu)"] for s in (0, 4)}
    for name, _ in cases:
        w0, w4 = results[0][name], results[4][name]
        c0, c4 = results[0][name + " (cpu)"], results[4][name + " (cpu)"]
        print(
            f"| {name} | {w0:.0f} / {w4:.0f} | {w0 / floor[0]:.2f} / {w4 / floor[4]:.2f} | "
            f"{c0:.0f} / {c4:.0f} | {c0 / fcpu[0]:.2f} / {c4 / fcpu[4]:.2f} |"
        )
    if worker is None:
        print(f"| pyrender (1 directional light, MSAA 4) | {why} | | | |")
    else:
        worker.close()
        py, pyc = results[4]["pyrender"], results[4]["pyrender (cpu)"]
        print(
            f"| pyrender (1 directional light, its MSAA 4) | - / {py:.0f} | - / "
            f"{py / floor[4]:.2f} | - / {pyc:.0f} | - / {pyc / fcpu[4]:.2f} |"
        )
        l4 = "envshade.render lights (1 light)"
        print(
            f"# envshade lights (1 light, MSAA 4) / pyrender: wall "
            f"{results[4][l4] / py:.2f}, CPU {results[4][l4 + ' (cpu)'] / pyc:.2f}"
        )
    m = "envshade.render mirror + skybox"
    print(
        "# headline, envshade.render mirror + skybox / floor: wall "
        + " / ".join(f"{results[s][m] / floor[s]:.2f}" for s in (0, 4))
        + ", CPU "
        + " / ".join(f"{results[s][m + ' (cpu)'] / fcpu[s]:.2f}" for s in (0, 4))
        + " (MSAA 0 / 4)"
    )


if __name__ == "__main__":
    main()
