"""The renderer's passes besides the objects themselves: background, outlines, edges, back
faces (two-interface glass) and dynamic cube maps.

Each function takes the :class:`~.renderer.Renderer` whose state it uses; targets are made
once per renderer and reused every frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...conventions import CUBE_MAJOR_AXIS, CUBE_MAJOR_SIGN, CUBE_SC, CUBE_TC
from ...envmap import EnvMap
from ..camera import perspective
from ..scene import SceneObject
from .binding import mat3_bytes, mat4_bytes, set_uniform, vec3, write_uniform

__all__ = [
    "cube_face_view",
    "draw_background",
    "draw_outlines",
    "draw_edges",
    "draw_backfaces",
    "update_dynamic",
    "float_targets",
    "EDGE_SUPERSAMPLE",
]

Objects = list[tuple[SceneObject, dict[str, Any]]]

#: Screen-space edges are found at this many times the image size in each direction, and
#: each pixel draws the fraction of its fine pixels that are edges (coverage).
EDGE_SUPERSAMPLE = 2


def cube_face_view(centre: Any, face: int) -> NDArray[np.float64]:
    """World-to-eye matrix whose image is cube face ``face`` seen from ``centre``.

    Eye x is the face's sc axis, eye y its tc axis and the eye looks down the major axis, so
    with a 90 degree square projection the framebuffer (row 0 at the bottom, as read back) is
    exactly the face array of :mod:`envshade.conventions`. The rotation is proper
    (determinant +1), so front faces stay counter-clockwise.
    """
    r = np.zeros((3, 3))
    r[0, CUBE_SC[face, 0]] = CUBE_SC[face, 1]
    r[1, CUBE_TC[face, 0]] = CUBE_TC[face, 1]
    r[2, CUBE_MAJOR_AXIS[face]] = -CUBE_MAJOR_SIGN[face]
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = -r @ np.asarray(centre, float)
    return m


def float_targets(ctx: Any, size: tuple[int, int], n: int) -> tuple[Any, ...]:
    """(framebuffer, n RGBA float32 textures (nearest filtering), depth buffer) of ``size``."""
    import moderngl

    texs = [ctx.texture(size, 4, dtype="f4") for _ in range(n)]
    for t in texs:
        t.filter = (moderngl.NEAREST, moderngl.NEAREST)
    depth = ctx.depth_renderbuffer(size)
    return (ctx.framebuffer(texs, depth), *texs, depth)


def draw_background(
    r: Any, env_tex: Any, view: NDArray[np.float64], proj: NDArray[np.float64]
) -> None:
    """The environment behind the objects: a full-screen triangle at the far plane, depth
    test <=, so only uncovered pixels run the cube lookup (early depth rejection)."""
    rot = np.eye(4)
    rot[:3, :3] = view[:3, :3]
    sky = r.program("fullscreen", "skybox")
    env_tex.use(0)
    write_uniform(sky, "u_inv_view_proj_rot", mat4_bytes(np.linalg.inv(proj @ rot)))
    set_uniform(sky, "u_env", 0)
    r.set_env_frame(sky)
    ctx = r.ctx
    ctx.enable(ctx.DEPTH_TEST)
    ctx.depth_func = "<="
    r.screen_vao(sky).render(vertices=3)
    ctx.depth_func = "<"
    ctx.disable(ctx.DEPTH_TEST)


def draw_outlines(
    r: Any, hull: Objects, vp: NDArray[np.float64], viewport: tuple[int, int]
) -> None:
    """Inverted-hull outlines: back faces pushed out by a constant screen width."""
    if not hull:
        return
    ctx = r.ctx
    prog = r.program("outline", "outline")
    ctx.enable(ctx.CULL_FACE | ctx.DEPTH_TEST)
    ctx.cull_face = "front"
    for obj, p in hull:
        r.set_transform(prog, obj.transform, vp)
        set_uniform(prog, "u_viewport", (float(viewport[0]), float(viewport[1])))
        set_uniform(prog, "u_width", float(p["outline"]))
        set_uniform(prog, "u_color", vec3(p["outline_color"]))
        r.cache.mesh(obj.mesh).vao(ctx, prog).render()
    ctx.cull_face = "back"
    ctx.disable(ctx.CULL_FACE)


def draw_buffer(
    r: Any,
    fbo: Any,
    program: str,
    objects: Objects,
    view: NDArray[np.float64],
    proj: NDArray[np.float64],
    eye: NDArray[np.float64],
    ids: bool = False,
    cull: str | None = None,
) -> None:
    """Every object into ``fbo`` (cleared) with the mesh program ``program``, depth-tested;
    with ``ids`` each object's index + 1 as ``u_object_id``; ``cull``: faces to cull."""
    ctx = r.ctx
    fbo.use()
    ctx.viewport = (0, 0, *fbo.size)
    fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    prog = r.program("mesh", program)
    vp = proj @ view
    set_uniform(prog, "u_camera_pos", vec3(eye))
    set_uniform(prog, "u_forward", vec3(-view[2, :3]))
    ctx.enable(ctx.DEPTH_TEST)
    if cull:
        ctx.enable(ctx.CULL_FACE)
        ctx.cull_face = cull
    for k, (obj, _) in enumerate(objects):
        r.set_transform(prog, obj.transform, vp)
        if ids:
            set_uniform(prog, "u_object_id", float(k + 1))
        r.cache.mesh(obj.mesh).vao(ctx, prog).render()
    ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE)
    ctx.cull_face = "back"


def draw_backfaces(
    r: Any,
    obj: SceneObject,
    view: NDArray[np.float64],
    proj: NDArray[np.float64],
    eye: NDArray[np.float64],
    size: tuple[int, int],
) -> tuple[Any, Any]:
    """The object's nearest back faces (front faces culled): (position, normal) textures."""
    key = ("back", size)
    if key not in r.targets:
        r.targets[key] = float_targets(r.ctx, size, 2)
    fbo, pos, nrm, _ = r.targets[key]
    draw_buffer(r, fbo, "backface", [(obj, {})], view, proj, eye, cull="front")
    return pos, nrm


def _screen_rect(
    size: tuple[int, int], objects: Objects, vp: NDArray[np.float64], width: float
) -> tuple[int, int, int, int] | None:
    """Pixel rectangle (x, y, w, h) holding every object's projected bounds, grown by the
    edge width; None when a box reaches behind the eye (then the whole screen)."""
    w, h = size
    lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
    corners = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    for obj, _ in objects:
        b = obj.world_bounds()
        pts = b[corners, [0, 1, 2]]
        c = np.concatenate([pts, np.ones((8, 1))], 1) @ vp.T
        if np.any(c[:, 3] <= 1e-9):
            return None
        ndc = c[:, :2] / c[:, 3:]
        lo, hi = np.minimum(lo, ndc.min(0)), np.maximum(hi, ndc.max(0))
    pad = int(np.ceil(width)) + 2
    x0 = int(np.clip(np.floor((lo[0] + 1) / 2 * w) - pad, 0, w))
    x1 = int(np.clip(np.ceil((hi[0] + 1) / 2 * w) + pad, 0, w))
    y0 = int(np.clip(np.floor((lo[1] + 1) / 2 * h) - pad, 0, h))
    y1 = int(np.clip(np.ceil((hi[1] + 1) / 2 * h) + pad, 0, h))
    return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))


def draw_edges(
    r: Any,
    objects: Objects,
    p: dict[str, Any],
    view: NDArray[np.float64],
    proj: NDArray[np.float64],
    eye: NDArray[np.float64],
) -> None:
    """Screen-space edges: a normal + depth pre-pass at EDGE_SUPERSAMPLE times the size, then
    a full-screen pass drawing each pixel's edge coverage (alpha-blended, anti-aliased)."""
    ss = EDGE_SUPERSAMPLE
    fine = (r.size[0] * ss, r.size[1] * ss)
    key = ("edges", fine)
    if key not in r.targets:
        r.targets[key] = float_targets(r.ctx, fine, 1)
    fbo, gnormal, _ = r.targets[key]
    pre = r.program("mesh", "edgebuf")
    write_uniform(pre, "u_view_rot", mat3_bytes(view[:3, :3]))
    draw_buffer(r, fbo, "edgebuf", objects, view, proj, eye)
    r.fbo.use()
    r.ctx.viewport = (0, 0, *r.size)
    prog = r.program("fullscreen", "edges")
    gnormal.use(0)
    set_uniform(prog, "u_gnormal", 0)
    set_uniform(prog, "u_width", max(1, int(round(p["edges"] * ss))))
    set_uniform(prog, "u_ss", ss)
    set_uniform(prog, "u_depth_threshold", float(p["edge_depth"]))
    set_uniform(prog, "u_normal_threshold", float(p["edge_normal"]))
    set_uniform(prog, "u_color", vec3(p["edge_color"]))
    set_uniform(prog, "u_ndc_to_eye", (1.0 / float(proj[0, 0]), 1.0 / float(proj[1, 1])))
    rect = _screen_rect(r.size, objects, proj @ view, p["edges"])
    ctx = r.ctx
    if rect is not None:
        ctx.scissor = rect  # no edge can lie outside the objects' screen box
    ctx.enable(ctx.BLEND)
    ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA, ctx.ONE, ctx.ONE_MINUS_SRC_ALPHA
    try:
        r.screen_vao(prog).render(vertices=3)
    finally:
        ctx.scissor = None
        ctx.disable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA


def update_dynamic(
    r: Any, obj: SceneObject, p: dict[str, Any], objects: Objects, env: EnvMap
) -> Any:
    """Render the scene without ``obj`` into a cube map from its centre (six passes)."""
    import moderngl

    ctx = r.ctx
    n = int(p["cube_size"])
    entry = r.dynamic.get(id(obj))
    if entry is not None and entry[0].size[0] != n:
        for o in (*entry[:3], *entry[3]):
            o.release()
        entry = None
    if entry is None:
        cube = ctx.texture_cube((n, n), 3, dtype="f4")
        color = ctx.texture((n, n), 3, dtype="f4")
        depth = ctx.depth_renderbuffer((n, n))
        fbo = ctx.framebuffer([color], depth)
        pbo = ctx.buffer(reserve=n * n * 3 * 4)
        entry = (cube, fbo, pbo, (color, depth))
        r.dynamic[id(obj)] = entry
    cube, fbo, pbo, _ = entry
    centre = obj.centre()
    b = obj.world_bounds()
    near = 0.02 * float(np.linalg.norm(b[1] - b[0])) + 1e-3
    proj = perspective(np.pi / 2, 1.0, near, 1000.0)
    env_tex = r.cache.env_texture(env)
    fbo.use()
    ctx.viewport = (0, 0, n, n)
    front = ctx.front_face
    ctx.front_face = "ccw"
    try:
        for face in range(6):
            view = cube_face_view(centre, face)
            fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            r.draw_objects(objects, env, view, proj, centre, (n, n), skip=obj)
            draw_background(r, env_tex, view, proj)
            fbo.read_into(pbo, components=3, dtype="f4")
            cube.write(face, pbo)
    finally:
        ctx.front_face = front
    cube.build_mipmaps()
    cube.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    return cube
