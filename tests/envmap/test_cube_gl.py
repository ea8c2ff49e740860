"""The real OpenGL driver (Mesa llvmpipe) as the oracle for cube lookup and seamless filtering."""

from __future__ import annotations

import numpy as np

from envshade.envmap import CubeMap, cube_lookup
from tests.conftest import requires_gl


def _probe(cube: np.ndarray, dirs: np.ndarray, linear: bool) -> np.ndarray:
    import moderngl

    from envshade.render.gl.context import get_context, load_shader

    ctx = get_context()
    h, w = dirs.shape[:2]
    n = cube.shape[1]
    prog = ctx.program(
        vertex_shader=load_shader("cubeprobe.vert.glsl"),
        fragment_shader=load_shader("cubeprobe.frag.glsl"),
    )
    tdirs = ctx.texture((w, h), 3, np.ascontiguousarray(dirs, "f4").tobytes(), dtype="f4")
    tdirs.filter = (moderngl.NEAREST, moderngl.NEAREST)
    tcube = ctx.texture_cube((n, n), 3, np.ascontiguousarray(cube, "f4").tobytes(), dtype="f4")
    f = moderngl.LINEAR if linear else moderngl.NEAREST
    tcube.filter = (f, f)
    out = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[out])
    fbo.use()
    ctx.viewport = (0, 0, w, h)
    tdirs.use(0)
    tcube.use(1)
    prog["u_dirs"].value = 0
    prog["u_cube"].value = 1
    vao = ctx.vertex_array(prog, [])
    vao.render(moderngl.TRIANGLES, vertices=3)
    img = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)
    for obj in (vao, fbo, out, tcube, tdirs, prog):
        obj.release()
    return img[..., :3]


def _random_dirs(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    d = rng.normal(size=(h, w, 3))
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@requires_gl
def test_cube_lookup_agrees_with_the_driver() -> None:
    n = 16
    f, j, i = np.meshgrid(np.arange(6), np.arange(n), np.arange(n), indexing="ij")
    code = np.stack([f, i, j], axis=-1).astype(np.float32)  # texel encodes (face, column, row)
    rng = np.random.default_rng(7)
    dirs = _random_dirs(rng, 128, 128)
    gl = np.rint(_probe(code, dirs, linear=False)).astype(int)
    face, s, t = cube_lookup(dirs)
    cpu = np.stack(
        [face, np.minimum((s * n).astype(int), n - 1), np.minimum((t * n).astype(int), n - 1)], -1
    )
    # Leave out directions within float32 rounding of a face or texel boundary.
    a = np.sort(np.abs(dirs), axis=-1)
    clear = (a[..., 2] - a[..., 1] > 1e-5) & (np.abs(s * n - np.rint(s * n)) > 1e-4)
    clear &= np.abs(t * n - np.rint(t * n)) > 1e-4
    assert clear.mean() > 0.99
    assert np.array_equal(gl[clear], cpu[clear])


@requires_gl
def test_seamless_bilinear_agrees_with_the_driver() -> None:
    n = 8
    rng = np.random.default_rng(8)
    cube = CubeMap(rng.random((6, n, n, 3)).astype(np.float32))
    # directions concentrated near edges and corners, where seamless filtering matters
    dirs = _random_dirs(rng, 96, 96)
    dirs = np.sign(dirs) * np.abs(dirs) ** 0.3
    dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
    gl = _probe(cube.data, dirs, linear=True)
    ours = cube.sample(dirs, "bilinear")
    # llvmpipe quantises bilinear weights to 8 bits: errors up to ~1/256 of the texel range
    err = np.abs(gl - ours)
    assert err.max() < 1.5e-2, err.max()
    assert err.mean() < 2e-3, err.mean()
