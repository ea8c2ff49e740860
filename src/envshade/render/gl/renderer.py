"""The moderngl renderer: cube-map environment, meshes, skybox, MSAA float framebuffer."""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...envmap import CubeMap, EnvMap
from ...errors import EnvshadeError
from ...geom import Mesh
from ..camera import Camera
from .context import get_context, load_shader

__all__ = ["Renderer", "SHADERS"]

SHADERS = ("mirror",)


def _mat4(m: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()  # GLSL matrices are column-major


def _mat3(m: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()


class Renderer:
    """Draws meshes with environment shading into an offscreen float framebuffer.

    Uploads are cached per object: the same Mesh or EnvMap passed again reuses its GPU
    buffers or cube texture, so a turntable loop pays only for frames.
    """

    def __init__(self, size: tuple[int, int] = (1024, 768), msaa: int = 4) -> None:
        self.ctx = get_context()
        self.size = (int(size[0]), int(size[1]))
        self.msaa = max(0, int(msaa))
        self._programs: dict[str, Any] = {}
        self._meshes: weakref.WeakKeyDictionary[Mesh, tuple[Any, Any, Any]] = (
            weakref.WeakKeyDictionary()
        )
        self._envs: weakref.WeakKeyDictionary[EnvMap, Any] = weakref.WeakKeyDictionary()
        self._make_framebuffers()
        self._empty_vao = self.ctx.vertex_array(self.program("skybox"), [])

    # -- resources -----------------------------------------------------------------------
    def _make_framebuffers(self) -> None:
        ctx, size = self.ctx, self.size
        samples = min(self.msaa, ctx.max_samples) if self.msaa > 1 else 0
        self.samples = samples
        self._color = ctx.renderbuffer(size, 4, samples=samples, dtype="f4")
        self._depth = ctx.depth_renderbuffer(size, samples=samples)
        self.fbo = ctx.framebuffer([self._color], self._depth)
        if samples:
            self._resolve_color = ctx.renderbuffer(size, 4, dtype="f4")
            self.resolve_fbo = ctx.framebuffer([self._resolve_color])
        else:
            self.resolve_fbo = self.fbo

    def program(self, name: str) -> Any:
        """Compiled program ``NAME.vert`` + ``NAME.frag`` from the shaders folder (cached)."""
        if name not in self._programs:
            self._programs[name] = self.ctx.program(
                vertex_shader=load_shader(f"{name}.vert"),
                fragment_shader=load_shader(f"{name}.frag"),
            )
        return self._programs[name]

    def env_texture(self, env: EnvMap, face_size: int | None = None) -> Any:
        """The environment as a mipmapped, seamlessly filtered GL cube texture (cached)."""
        tex = self._envs.get(env)
        if tex is not None:
            return tex
        if isinstance(env, CubeMap):
            cube = env
        else:
            if face_size is None:
                face_size = int(max(16, min(1024, 2 ** round(np.log2(env.data.shape[1] / 4)))))
            cube = env.to_cube(face_size)
        data = np.ascontiguousarray(cube.data[..., :3], dtype="f4")
        n = cube.size
        tex = self.ctx.texture_cube((n, n), 3, data.tobytes(), dtype="f4")
        tex.build_mipmaps()
        import moderngl

        tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        self._envs[env] = tex
        return tex

    def mesh_buffers(self, mesh: Mesh, program: Any) -> Any:
        """Vertex array of a mesh's positions and normals for ``program`` (cached per mesh)."""
        entry = self._meshes.get(mesh)
        if entry is None:
            m = mesh.with_normals()
            assert m.normals is not None
            vb = np.hstack([m.vertices, m.normals]).astype("f4")
            vbo = self.ctx.buffer(vb.tobytes())
            ibo = self.ctx.buffer(m.triangles().astype("i4").tobytes())
            entry = (vbo, ibo, {})
            self._meshes[mesh] = entry
        vbo, ibo, vaos = entry
        key = id(program)
        if key not in vaos:
            vaos[key] = self.ctx.vertex_array(
                program, [(vbo, "3f 3f", "in_position", "in_normal")], ibo
            )
        return vaos[key]

    # -- drawing -------------------------------------------------------------------------
    def render(
        self,
        mesh: Mesh | None,
        env: EnvMap,
        camera: Camera,
        shader: str = "mirror",
        model: NDArray[np.float64] | None = None,
        background: bool = True,
        tint: tuple[float, float, float] = (1.0, 1.0, 1.0),
    ) -> NDArray[np.float32]:
        """Render one frame; returns linear radiance (H, W, 3) float32, row 0 at the top."""
        if shader not in SHADERS:
            raise EnvshadeError(f"unknown shader {shader!r}: use one of {', '.join(SHADERS)}")
        ctx = self.ctx
        w, h = self.size
        view = camera.view()
        proj = camera.projection(w / h)
        tex = self.env_texture(env)
        self.fbo.use()
        ctx.viewport = (0, 0, w, h)
        ctx.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        tex.use(0)
        if background:
            rot = np.eye(4)
            rot[:3, :3] = view[:3, :3]
            sky = self.program("skybox")
            sky["u_inv_view_proj_rot"].write(_mat4(np.linalg.inv(proj @ rot)))
            sky["u_env"].value = 0
            ctx.disable(ctx.DEPTH_TEST)
            self._empty_vao.render(vertices=3)
        if mesh is not None:
            mdl = np.eye(4) if model is None else np.asarray(model, float)
            prog = self.program(shader)
            prog["u_model"].write(_mat4(mdl))
            prog["u_normal_matrix"].write(_mat3(np.linalg.inv(mdl[:3, :3]).T))
            prog["u_view_proj"].write(_mat4(proj @ view))
            prog["u_camera_pos"].value = tuple(float(x) for x in camera.eye)
            prog["u_env"].value = 0
            prog["u_tint"].value = tuple(float(x) for x in tint)
            ctx.enable(ctx.DEPTH_TEST)
            self.mesh_buffers(mesh, prog).render()
            ctx.disable(ctx.DEPTH_TEST)
        if self.resolve_fbo is not self.fbo:
            ctx.copy_framebuffer(self.resolve_fbo, self.fbo)
        raw = self.resolve_fbo.read(components=3, dtype="f4")
        img = np.frombuffer(raw, dtype=np.float32).reshape(h, w, 3)
        return np.ascontiguousarray(img[::-1])

    def release(self) -> None:
        """Free the framebuffers and cached GPU objects."""
        for vbo, ibo, vaos in list(self._meshes.values()):
            for vao in vaos.values():
                vao.release()
            vbo.release()
            ibo.release()
        self._meshes.clear()
        for tex in list(self._envs.values()):
            tex.release()
        self._envs.clear()
        for obj in (self.fbo, self._color, self._depth):
            obj.release()
        if self.resolve_fbo is not self.fbo:
            self.resolve_fbo.release()
            self._resolve_color.release()
