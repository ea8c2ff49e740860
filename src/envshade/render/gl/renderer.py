"""The moderngl renderer: scenes of meshes with every environment shader, outlines, edges,
dynamic cube maps, a float G-buffer, an MSAA float framebuffer and readback.

One program per effect (``shaders/<effect>.frag.glsl`` with ``mesh.vert.glsl``); GPU resources
are cached per Python object (mesh, environment), so a turntable loop pays for frames only.
"""

from __future__ import annotations

import copy
import weakref
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...envmap import CubeMap, EnvMap
from ...errors import EnvshadeError
from ...geom import Mesh
from .. import ibl
from ..camera import Camera, perspective
from ..compose import parse_background
from ..params import SHADERS, parse_env_intensity, parse_env_rotation, resolve_params
from ..scene import Material, Scene, SceneObject
from .context import get_context, load_shader

__all__ = ["Renderer", "SHADERS", "GBuffer", "cube_face_view"]


def _mat4(m: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()  # GLSL matrices are column-major


def _mat3(m: NDArray[np.float64]) -> bytes:
    return np.ascontiguousarray(m.T, dtype="f4").tobytes()


def _vec3(v: Any) -> tuple[float, float, float]:
    a = np.asarray(v, float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


#: Clip-space Y flip: images come out of the framebuffer top row first (no copy to flip).
_FLIP_Y = np.diag([1.0, -1.0, 1.0, 1.0])


def _set(prog: Any, name: str, value: Any) -> None:
    """Set a uniform; ones the GLSL compiler optimised away are skipped."""
    if name in prog:
        prog[name].value = value


def _write(prog: Any, name: str, data: bytes) -> None:
    if name in prog:
        prog[name].write(data)


def cube_face_view(centre: Any, face: int) -> NDArray[np.float64]:
    """World-to-eye matrix whose image is cube face ``face`` seen from ``centre``.

    Eye x is the face's sc axis, eye y its tc axis and the eye looks down the major axis, so
    with a 90 degree square projection the framebuffer (row 0 at the bottom, as read back) is
    exactly the face array of :mod:`envshade.conventions`. The rotation is proper
    (determinant +1), so front faces stay counter-clockwise.
    """
    from ...conventions import CUBE_MAJOR_AXIS, CUBE_MAJOR_SIGN, CUBE_SC, CUBE_TC

    r = np.zeros((3, 3))
    r[0, CUBE_SC[face, 0]] = CUBE_SC[face, 1]
    r[1, CUBE_TC[face, 0]] = CUBE_TC[face, 1]
    r[2, CUBE_MAJOR_AXIS[face]] = -CUBE_MAJOR_SIGN[face]
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = -r @ np.asarray(centre, float)
    return m


@dataclass
class GBuffer:
    """Float G-buffer of one view, row 0 at the top: what every fragment shader sees.

    position (H, W, 3) world; normal (H, W, 3) unit, facing the eye; view (H, W, 3) unit,
    surface to eye; depth (H, W) eye-space distance along the view axis; covered (H, W) bool;
    object (H, W) int, index of the object (-1: background); ray (H, W, 3) unit world
    direction of each pixel centre (for the background; None unless asked for).
    """

    position: NDArray[np.float32]
    normal: NDArray[np.float32]
    view: NDArray[np.float32]
    depth: NDArray[np.float32]
    covered: NDArray[np.bool_]
    object: NDArray[np.int64]
    ray: NDArray[np.float64] | None = field(default=None, repr=False)


class _EnvResources:
    """GPU inputs derived from one environment, built on first use."""

    def __init__(self) -> None:
        self.cube: Any = None
        self.irradiance: Any = None
        self.sh: NDArray[np.float64] | None = None
        self.lights: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self.specular: list[Any] | None = None
        self.brightest: NDArray[np.float64] | None = None


class Renderer:
    """Draws scenes with environment shading into an offscreen float framebuffer.

    size : (width, height) pixels; msaa : samples (0 or 1: none); env_mipmaps : trilinear
    filtering of the environment cube (False: bilinear on the base level, for exact tests).
    Uploads are cached per object: the same Mesh or EnvMap passed again reuses its GPU
    buffers and textures.
    """

    def __init__(
        self, size: tuple[int, int] = (1024, 768), msaa: int = 4, env_mipmaps: bool = True
    ) -> None:
        self.ctx = get_context()
        self.size = (int(size[0]), int(size[1]))
        if min(self.size) < 1 or max(self.size) > self.ctx.info["GL_MAX_RENDERBUFFER_SIZE"]:
            raise EnvshadeError(f"image size {self.size[0]}x{self.size[1]} is not supported")
        self.msaa = max(0, int(msaa))
        self.env_mipmaps = bool(env_mipmaps)
        self._programs: dict[tuple[str, str], Any] = {}
        self._meshes: weakref.WeakKeyDictionary[Mesh, tuple[Any, Any, dict[int, Any]]] = (
            weakref.WeakKeyDictionary()
        )
        self._envs: weakref.WeakKeyDictionary[EnvMap, _EnvResources] = weakref.WeakKeyDictionary()
        self._ramps: dict[tuple[bytes, int, str], Any] = {}
        self._lut: Any = None
        self._dynamic: dict[int, tuple[Any, Any, Any, Any]] = {}
        self._lights_ubo = self.ctx.buffer(reserve=2 * 256 * 16)
        self._make_framebuffers()
        self._empty_vao = self.ctx.vertex_array(self.program("fullscreen", "skybox"), [])
        self._gbuf: tuple[Any, ...] | None = None
        self._edgebuf: tuple[Any, ...] | None = None
        # The environment's frame for the frame being drawn: world -> env rotation and gain.
        self._env_rot = np.eye(3)
        self._env_gain = 1.0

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

    def _gbuffer_targets(self) -> tuple[Any, ...]:
        if self._gbuf is None:
            self._gbuf = self._float_targets(3)
        return self._gbuf

    def _float_targets(self, n: int) -> tuple[Any, ...]:
        """(framebuffer, n RGBA float32 textures (nearest filtering), depth buffer) of the
        renderer's size."""
        import moderngl

        ctx = self.ctx
        texs = [ctx.texture(self.size, 4, dtype="f4") for _ in range(n)]
        for t in texs:
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        depth = ctx.depth_renderbuffer(self.size)
        return (ctx.framebuffer(texs, depth), *texs, depth)

    def program(self, vert: str, frag: str | None = None) -> Any:
        """Compiled program ``VERT.vert.glsl`` + ``FRAG.frag.glsl`` (one argument: mesh + it)."""
        if frag is None:
            vert, frag = "mesh", vert
        key = (vert, frag)
        if key not in self._programs:
            self._programs[key] = self.ctx.program(
                vertex_shader=load_shader(f"{vert}.vert.glsl"),
                fragment_shader=load_shader(f"{frag}.frag.glsl"),
            )
        return self._programs[key]

    def _cube_texture(self, cube: CubeMap, mipmaps: bool) -> Any:
        import moderngl

        data = np.ascontiguousarray(cube.data[..., :3], dtype="f4")
        tex = self.ctx.texture_cube((cube.size, cube.size), 3, data.tobytes(), dtype="f4")
        if mipmaps:
            tex.build_mipmaps()
            tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
        else:
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        return tex

    def _env(self, env: EnvMap) -> _EnvResources:
        res = self._envs.get(env)
        if res is None:
            res = _EnvResources()
            self._envs[env] = res
        return res

    def env_texture(self, env: EnvMap, face_size: int | None = None) -> Any:
        """The environment as a seamlessly filtered GL cube texture (cached)."""
        res = self._env(env)
        if res.cube is None:
            res.cube = self._cube_texture(ibl.env_cube(env, face_size), self.env_mipmaps)
        return res.cube

    def _irradiance_texture(self, env: EnvMap) -> Any:
        res = self._env(env)
        if res.irradiance is None:
            res.irradiance = self._cube_texture(ibl.irradiance_cube(env), False)
        return res.irradiance

    def _specular_textures(self, env: EnvMap) -> list[Any]:
        res = self._env(env)
        if res.specular is None:
            res.specular = [self._cube_texture(c, False) for c in ibl.specular_levels(env)]
        return res.specular

    def _lut_texture(self) -> Any:
        if self._lut is None:
            import moderngl

            lut = np.ascontiguousarray(ibl.split_sum_lut(), dtype="f4")
            self._lut = self.ctx.texture((lut.shape[1], lut.shape[0]), 2, lut.tobytes(), dtype="f4")
            self._lut.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._lut.repeat_x = self._lut.repeat_y = False
        return self._lut

    def _ramp_texture(self, table: NDArray[np.float32], filter: str) -> Any:
        import moderngl

        t = np.ascontiguousarray(np.asarray(table, "f4").reshape(-1, 3))
        key = (t.tobytes(), len(t), filter)
        tex = self._ramps.get(key)
        if tex is None:
            tex = self.ctx.texture((len(t), 1), 3, t.tobytes(), dtype="f4")
            f = moderngl.NEAREST if filter == "nearest" else moderngl.LINEAR
            tex.filter = (f, f)
            tex.repeat_x = tex.repeat_y = False
            self._ramps[key] = tex
        return tex

    def set_env_inputs(
        self,
        env: EnvMap,
        irradiance: CubeMap | None = None,
        sh: Any = None,
        lights: tuple[Any, Any] | None = None,
        specular: list[CubeMap] | None = None,
        lut: Any = None,
    ) -> None:
        """Supply precomputed shader inputs for ``env`` instead of the built-in ones.

        irradiance : CubeMap of E; sh : (9, 3) irradiance coefficients; lights : (k, 3)
        directions and (k, 3) intensities (stored for every ``lights`` count); specular :
        prefiltered cubes for roughness k / (len - 1); lut : (H, W, 2) split-sum table.
        """
        import moderngl

        res = self._env(env)
        if irradiance is not None:
            res.irradiance = self._cube_texture(irradiance, False)
        if sh is not None:
            res.sh = np.asarray(sh, np.float64).reshape(9, 3)
        if lights is not None:
            d, i = (np.asarray(a, np.float64).reshape(-1, 3) for a in lights)
            res.lights = {k: (d, i) for k in range(1, 257)}
        if specular is not None:
            res.specular = [self._cube_texture(c, False) for c in specular]
        if lut is not None:
            t = np.ascontiguousarray(np.asarray(lut, "f4")[..., :2])
            self._lut = self.ctx.texture((t.shape[1], t.shape[0]), 2, t.tobytes(), dtype="f4")
            self._lut.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._lut.repeat_x = self._lut.repeat_y = False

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

    # -- drawing helpers -----------------------------------------------------------------
    def _bind_material(
        self, prog: Any, shader: str, p: dict[str, Any], env: EnvMap, env_tex: Any
    ) -> None:
        if shader in ("mirror", "glass"):
            env_tex.use(0)
            _set(prog, "u_env", 0)
            _set(prog, "u_tint", _vec3(p["tint"]))
            if shader == "mirror":
                _set(prog, "u_fresnel", float(p["fresnel"]))
                _set(prog, "u_f0", float(p["f0"]))
            else:
                _set(prog, "u_ior", float(p["ior"]))
                _set(prog, "u_dispersion", float(p["dispersion"]))
        elif shader == "diffuse":
            self._irradiance_texture(env).use(1)
            _set(prog, "u_irradiance", 1)
            _set(prog, "u_albedo", _vec3(p["albedo"]))
        elif shader == "sh":
            res = self._env(env)
            if res.sh is None:
                res.sh = ibl.sh9_irradiance(env)
            _write(prog, "u_sh", np.asarray(res.sh, "f4").tobytes())
            _set(prog, "u_albedo", _vec3(p["albedo"]))
        elif shader == "lights":
            res = self._env(env)
            k = int(p["lights"])
            if k not in res.lights:
                res.lights[k] = ibl.directional_lights(env, k)
            d, i = res.lights[k]
            n = min(len(d), 256)
            block = np.zeros((2, 256, 4), "f4")
            block[0, :n, :3] = d[:n]
            block[1, :n, :3] = i[:n]
            self._lights_ubo.write(block.tobytes())
            self._lights_ubo.bind_to_uniform_block(0)
            prog["Lights"].binding = 0
            _set(prog, "u_n_lights", n)
            _set(prog, "u_albedo", _vec3(p["albedo"]))
        elif shader == "pbr":
            self._irradiance_texture(env).use(1)
            spec = self._specular_textures(env)
            lod = float(p["roughness"]) * (len(spec) - 1)
            l0 = int(np.floor(lod))
            l1 = min(l0 + 1, len(spec) - 1)
            spec[l0].use(2)
            spec[l1].use(3)
            self._lut_texture().use(4)
            _set(prog, "u_irradiance", 1)
            _set(prog, "u_spec0", 2)
            _set(prog, "u_spec1", 3)
            _set(prog, "u_spec_mix", lod - l0)
            _set(prog, "u_lut", 4)
            _set(prog, "u_albedo", _vec3(p["albedo"]))
            _set(prog, "u_roughness", float(p["roughness"]))
            _set(prog, "u_metalness", float(p["metalness"]))
        elif shader == "toon":
            filt = p["ramp_filter"]
            for unit, name in ((5, "diffuse_ramp"), (6, "specular_ramp"), (7, "edge_ramp")):
                self._ramp_texture(toon_ramps(p)[name], filt).use(unit)
                prog[f"u_{name}"].value = unit
            _set(prog, "u_light_dir", _vec3(self.toon_light(p, env)))
            _set(prog, "u_shininess", float(p["shininess"]))
        else:  # pragma: no cover - resolve_params rejects unknown shaders
            raise EnvshadeError(f"unknown shader {shader!r}")

    def toon_light(self, params: dict[str, Any], env: EnvMap) -> NDArray[np.float64]:
        """The toon light direction: the parameter, or the environment's brightest direction."""
        if params["light"] != "env":
            return np.asarray(params["light"], float)
        res = self._env(env)
        if res.brightest is None:
            res.brightest = ibl.brightest_direction(env)
        return np.asarray(self._env_rot.T @ res.brightest, np.float64)  # env frame -> world

    def _set_env_frame(self, prog: Any, world: bool = False) -> None:
        """The environment rotation and intensity (``world``: identity and 1, for a dynamic
        cube that already holds the turned, scaled environment)."""
        _write(prog, "u_env_rotation", _mat3(np.eye(3) if world else self._env_rot))
        _set(prog, "u_env_intensity", 1.0 if world else float(self._env_gain))

    def _set_transform(
        self, prog: Any, model: NDArray[np.float64], vp: NDArray[np.float64]
    ) -> None:
        _write(prog, "u_model", _mat4(model))
        _write(prog, "u_normal_matrix", _mat3(np.linalg.inv(model[:3, :3]).T))
        _write(prog, "u_view_proj", _mat4(vp))

    def _draw_background(
        self, env_tex: Any, view: NDArray[np.float64], proj: NDArray[np.float64]
    ) -> None:
        rot = np.eye(4)
        rot[:3, :3] = view[:3, :3]
        sky = self.program("fullscreen", "skybox")
        env_tex.use(0)
        _write(sky, "u_inv_view_proj_rot", _mat4(np.linalg.inv(proj @ rot)))
        _set(sky, "u_env", 0)
        self._set_env_frame(sky)
        # Drawn after the objects at the far plane with depth test <=: only uncovered pixels
        # run the cube lookup (early depth rejection skips the rest).
        ctx = self.ctx
        ctx.enable(ctx.DEPTH_TEST)
        ctx.depth_func = "<="
        self._empty_vao.render(vertices=3)
        ctx.depth_func = "<"
        ctx.disable(ctx.DEPTH_TEST)

    def _draw_objects(
        self,
        objects: list[tuple[SceneObject, dict[str, Any]]],
        env: EnvMap,
        view: NDArray[np.float64],
        proj: NDArray[np.float64],
        eye: NDArray[np.float64],
        viewport: tuple[int, int],
        skip: SceneObject | None = None,
        outlines: bool = True,
    ) -> None:
        ctx = self.ctx
        vp = proj @ view
        ctx.enable(ctx.DEPTH_TEST)
        for obj, p in objects:
            if obj is skip:
                continue
            shader = obj.material.shader
            prog = self.program(shader)
            self._set_transform(prog, obj.transform, vp)
            _set(prog, "u_camera_pos", _vec3(eye))
            env_tex = self._dynamic_texture(obj) if p["dynamic"] and obj is not skip else None
            self._set_env_frame(prog, world=env_tex is not None)
            if env_tex is None:
                env_tex = self.env_texture(env)
            self._bind_material(prog, shader, p, env, env_tex)
            self.mesh_buffers(obj.mesh, prog).render()
        if outlines:
            hull = [(o, p) for o, p in objects if p["outline"] > 0 and o is not skip]
            if hull:
                prog = self.program("outline", "outline")
                ctx.enable(ctx.CULL_FACE)
                front = ctx.front_face
                ctx.cull_face = "front"
                for obj, p in hull:
                    self._set_transform(prog, obj.transform, vp)
                    _set(prog, "u_viewport", (float(viewport[0]), float(viewport[1])))
                    _set(prog, "u_width", float(p["outline"]))
                    _set(prog, "u_color", _vec3(p["outline_color"]))
                    self.mesh_buffers(obj.mesh, prog).render()
                ctx.cull_face = "back"
                ctx.front_face = front
                ctx.disable(ctx.CULL_FACE)
        ctx.disable(ctx.DEPTH_TEST)

    def _dynamic_texture(self, obj: SceneObject) -> Any:
        entry = self._dynamic.get(id(obj))
        return None if entry is None else entry[0]

    def _update_dynamic(
        self, obj: SceneObject, p: dict[str, Any], objects: list[Any], env: EnvMap
    ) -> None:
        """Render the scene without ``obj`` into a cube map from its centre (six passes)."""
        import moderngl

        ctx = self.ctx
        n = int(p["cube_size"])
        entry = self._dynamic.get(id(obj))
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
            self._dynamic[id(obj)] = entry
        cube, fbo, pbo, _ = entry
        centre = obj.centre()
        b = obj.world_bounds()
        near = 0.02 * float(np.linalg.norm(b[1] - b[0])) + 1e-3
        proj = perspective(np.pi / 2, 1.0, near, 1000.0)
        env_tex = self.env_texture(env)
        fbo.use()
        ctx.viewport = (0, 0, n, n)
        ctx.front_face = "ccw"
        for face in range(6):
            view = cube_face_view(centre, face)
            fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
            self._draw_objects(objects, env, view, proj, centre, (n, n), skip=obj)
            self._draw_background(env_tex, view, proj)
            fbo.read_into(pbo, components=3, dtype="f4")
            cube.write(face, pbo)
        cube.build_mipmaps()
        cube.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)

    # -- public drawing ------------------------------------------------------------------
    def render(
        self,
        mesh: Mesh | Scene | None,
        env: EnvMap | None = None,
        camera: Camera | None = None,
        shader: str = "mirror",
        model: NDArray[np.float64] | None = None,
        background: Any = True,
        tint: tuple[float, float, float] | None = None,
        params: dict[str, Any] | None = None,
        env_rotation: Any = None,
        env_intensity: float | None = None,
    ) -> NDArray[np.float32]:
        """Render one frame; returns linear radiance (H, W, 3) float32, row 0 at the top.

        mesh : a Mesh (drawn with ``shader`` and ``params``; ``tint`` is the mirror/glass
        tint) or a Scene (its objects' materials are used). background : True/"env" for the
        environment, False/None for black, a colour, or "none": transparent, and the result
        is premultiplied RGBA (H, W, 4) with alpha the covered fraction of each pixel.
        env_rotation : (3, 3) or YAW,PITCH,ROLL degrees and env_intensity : turn and scale the
        environment (default: the scene's); see :class:`~envshade.render.Scene`.
        """
        scene = self._as_scene(mesh, shader, model, tint, params, env)
        if env_rotation is not None or env_intensity is not None:
            scene = copy.copy(scene)
            if env_rotation is not None:
                scene.env_rotation = parse_env_rotation(env_rotation)
            if env_intensity is not None:
                scene.env_intensity = parse_env_intensity(env_intensity)
        env_map = scene.env if env is None else env
        if env_map is None:
            from ...io import load_env

            env_map = load_env()
        if camera is None:
            camera = scene.camera
        if camera is None:
            camera = scene.framing_camera(aspect=self.size[0] / self.size[1])
        return self.render_scene(scene, env_map, camera, background)

    def _as_scene(
        self,
        mesh: Mesh | Scene | None,
        shader: str,
        model: NDArray[np.float64] | None,
        tint: tuple[float, float, float] | None,
        params: dict[str, Any] | None,
        env: EnvMap | None,
    ) -> Scene:
        if isinstance(mesh, Scene):
            return mesh
        if shader not in SHADERS:
            raise EnvshadeError(f"unknown shader {shader!r}: use one of {', '.join(SHADERS)}")
        scene = Scene(env=env)
        if mesh is not None:
            prm = dict(params or {})
            if tint is not None:
                prm.setdefault("tint", tint)
            key = (id(mesh), shader, repr(sorted(prm.items(), key=lambda kv: kv[0])))
            cached = getattr(self, "_last_scene", None)
            if cached is not None and cached[0] == key and cached[1] is mesh:
                obj = cached[2]
            else:
                obj = SceneObject(mesh, Material(shader, prm))
                self._last_scene = (key, mesh, obj)
            obj.transform = np.eye(4) if model is None else np.asarray(model, float)
            scene.objects.append(obj)
        return scene

    def render_scene(
        self, scene: Scene, env: EnvMap, camera: Camera, background: Any = True
    ) -> NDArray[np.float32]:
        """Draw every object of ``scene`` under ``env``; see :meth:`render`."""
        ctx = self.ctx
        w, h = self.size
        bg = parse_background(background)
        self._frame_env(scene)
        objects = [(o, resolve_params(o.material.shader, o.material.params)) for o in scene.objects]
        for obj, p in objects:
            if p["dynamic"]:
                self._update_dynamic(obj, p, objects, env)
        view = camera.view()
        proj = _FLIP_Y @ camera.projection(w / h)  # row 0 of the framebuffer is the top row
        eye = np.asarray(camera.eye, float)
        edge_objs = [p for _, p in objects if p["edges"] > 0]
        ctx.front_face = "cw"  # the flip mirrors the winding
        try:
            self._draw_view(objects, env, view, proj, eye, bg, edge_objs)
        finally:
            ctx.front_face = "ccw"
        if self.resolve_fbo is not self.fbo:
            ctx.copy_framebuffer(self.resolve_fbo, self.fbo)
        c = 4 if bg == "none" else 3
        img = np.empty((h, w, c), np.float32)  # a fresh, writable array: no extra copy
        self.resolve_fbo.read_into(img, components=c, dtype="f4")
        return img

    def _frame_env(self, scene: Scene) -> None:
        """Take the environment's rotation and intensity of ``scene`` for the next draws."""
        rot = scene.env_rotation
        self._env_rot = np.eye(3) if rot is None else np.asarray(rot, np.float64).T
        self._env_gain = float(scene.env_intensity)

    def _draw_view(
        self,
        objects: list[tuple[SceneObject, dict[str, Any]]],
        env: EnvMap,
        view: NDArray[np.float64],
        proj: NDArray[np.float64],
        eye: NDArray[np.float64],
        background: Any,
        edge_objs: list[dict[str, Any]],
    ) -> None:
        ctx = self.ctx
        w, h = self.size
        if edge_objs:
            self._draw_edge_buffer(objects, view, proj, eye)
        self.fbo.use()
        ctx.viewport = (0, 0, w, h)
        use_env = isinstance(background, str) and background == "env"
        if isinstance(background, str):  # env: the skybox covers it; none: transparent
            self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        else:
            self.fbo.clear(*_vec3(background), 1.0, depth=1.0)
        self._draw_objects(objects, env, view, proj, eye, (w, h))
        if use_env:
            self._draw_background(self.env_texture(env), view, proj)
        if edge_objs:
            self._draw_edges(edge_objs[0], self._screen_rect(objects, proj @ view, edge_objs[0]))

    def _draw_gbuffer(
        self,
        objects: list[tuple[SceneObject, dict[str, Any]]],
        view: NDArray[np.float64],
        proj: NDArray[np.float64],
        eye: NDArray[np.float64],
    ) -> None:
        self._draw_buffer(self._gbuffer_targets()[0], "gbuffer", objects, view, proj, eye, True)

    def _draw_edge_buffer(
        self,
        objects: list[tuple[SceneObject, dict[str, Any]]],
        view: NDArray[np.float64],
        proj: NDArray[np.float64],
        eye: NDArray[np.float64],
    ) -> None:
        if self._edgebuf is None:
            self._edgebuf = self._float_targets(1)
        self._draw_buffer(self._edgebuf[0], "edgebuf", objects, view, proj, eye, False)

    def _draw_buffer(
        self,
        fbo: Any,
        program: str,
        objects: list[tuple[SceneObject, dict[str, Any]]],
        view: NDArray[np.float64],
        proj: NDArray[np.float64],
        eye: NDArray[np.float64],
        ids: bool,
    ) -> None:
        """Every object into ``fbo`` (cleared) with the mesh program ``program``, depth-tested;
        with ``ids``, each object's index + 1 as ``u_object_id``."""
        ctx = self.ctx
        fbo.use()
        ctx.viewport = (0, 0, *self.size)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        prog = self.program(program)
        vp = proj @ view
        _set(prog, "u_camera_pos", _vec3(eye))
        _set(prog, "u_forward", _vec3(-view[2, :3]))
        ctx.enable(ctx.DEPTH_TEST)
        for k, (obj, _) in enumerate(objects):
            self._set_transform(prog, obj.transform, vp)
            if ids:
                _set(prog, "u_object_id", float(k + 1))
            self.mesh_buffers(obj.mesh, prog).render()
        ctx.disable(ctx.DEPTH_TEST)

    def _screen_rect(
        self,
        objects: list[tuple[SceneObject, dict[str, Any]]],
        vp: NDArray[np.float64],
        p: dict[str, Any],
    ) -> tuple[int, int, int, int] | None:
        """Pixel rectangle (x, y, w, h) holding every object's projected bounds, grown by the
        edge width; None when a box reaches behind the eye (then the whole screen)."""
        w, h = self.size
        lo, hi = np.array([np.inf, np.inf]), np.array([-np.inf, -np.inf])
        for obj, _ in objects:
            b = obj.world_bounds()
            c = (
                np.array(
                    [
                        [b[i, 0], b[j, 1], b[k, 2], 1.0]
                        for i in (0, 1)
                        for j in (0, 1)
                        for k in (0, 1)
                    ]
                )
                @ vp.T
            )
            if np.any(c[:, 3] <= 1e-9):
                return None
            ndc = c[:, :2] / c[:, 3:]
            lo, hi = np.minimum(lo, ndc.min(0)), np.maximum(hi, ndc.max(0))
        pad = int(np.ceil(p["edges"])) + 2
        x0 = int(np.clip(np.floor((lo[0] + 1) / 2 * w) - pad, 0, w))
        x1 = int(np.clip(np.ceil((hi[0] + 1) / 2 * w) + pad, 0, w))
        y0 = int(np.clip(np.floor((lo[1] + 1) / 2 * h) - pad, 0, h))
        y1 = int(np.clip(np.ceil((hi[1] + 1) / 2 * h) + pad, 0, h))
        return (x0, y0, max(0, x1 - x0), max(0, y1 - y0))

    def _draw_edges(self, p: dict[str, Any], rect: tuple[int, int, int, int] | None) -> None:
        assert self._edgebuf is not None
        prog = self.program("fullscreen", "edges")
        self._edgebuf[1].use(8)
        _set(prog, "u_gnormal", 8)
        _set(prog, "u_width", int(round(p["edges"])))
        _set(prog, "u_depth_threshold", float(p["edge_depth"]))
        _set(prog, "u_normal_threshold", float(p["edge_normal"]))
        _set(prog, "u_color", _vec3(p["edge_color"]))
        self.fbo.use()
        vao = getattr(self, "_edges_vao", None)
        if vao is None:
            vao = self._edges_vao = self.ctx.vertex_array(prog, [])
        if rect is not None:
            self.ctx.scissor = rect  # no edge can lie outside the objects' screen box
        try:
            vao.render(vertices=3)
        finally:
            self.ctx.scissor = None

    def gbuffer(
        self,
        mesh: Mesh | Scene,
        camera: Camera,
        model: NDArray[np.float64] | None = None,
        rays: bool = False,
    ) -> GBuffer:
        """Render the float G-buffer (no MSAA) of a mesh or scene; see :class:`GBuffer`."""
        scene = mesh if isinstance(mesh, Scene) else Scene([SceneObject(mesh)])
        self._frame_env(scene)
        if model is not None and not isinstance(mesh, Scene):
            scene.objects[0].transform = np.asarray(model, float)
        w, h = self.size
        view = camera.view()
        proj = camera.projection(w / h)
        eye = np.asarray(camera.eye, float)
        objects = [(o, {}) for o in scene.objects]
        self.ctx.front_face = "cw"
        try:  # the same flipped projection as render(), so the fragments are identical
            self._draw_gbuffer(objects, view, _FLIP_Y @ proj, eye)  # type: ignore[arg-type]
        finally:
            self.ctx.front_face = "ccw"
        _, gpos, gnrm, gview, _ = self._gbuffer_targets()

        def rd(t: Any) -> NDArray[np.float32]:
            return np.frombuffer(t.read(), dtype=np.float32).reshape(h, w, 4)

        pos, nrm, vw = rd(gpos), rd(gnrm), rd(gview)
        covered = pos[..., 3] > 0.5
        obj = np.where(covered, np.round(vw[..., 3]).astype(np.int64) - 1, -1)
        gb = GBuffer(pos[..., :3], nrm[..., :3], vw[..., :3], nrm[..., 3], covered, obj)
        if not rays:
            return gb
        # Pixel-centre rays for the background (the skybox's interpolation, in float64).
        xs = (np.arange(w) + 0.5) / w * 2 - 1
        ys = 1 - (np.arange(h) + 0.5) / h * 2
        rot = np.eye(4)
        rot[:3, :3] = view[:3, :3]
        inv = np.linalg.inv(proj @ rot)
        ndc = np.stack(np.broadcast_arrays(xs[None, :], ys[:, None], 1.0, 1.0), -1)
        wv = ndc @ inv.T
        ray = wv[..., :3] / wv[..., 3:]
        gb.ray = ray / np.linalg.norm(ray, axis=-1, keepdims=True)
        return gb

    def release(self) -> None:
        """Free the framebuffers and cached GPU objects."""
        for vbo, ibo, vaos in list(self._meshes.values()):
            for vao in vaos.values():
                vao.release()
            vbo.release()
            ibo.release()
        self._meshes.clear()
        for res in list(self._envs.values()):
            for t in [res.cube, res.irradiance, *(res.specular or [])]:
                if t is not None:
                    t.release()
        self._envs.clear()
        for tex in self._ramps.values():
            tex.release()
        self._ramps.clear()
        for cube, fbo, pbo, (color, depth) in self._dynamic.values():
            for o in (cube, fbo, pbo, color, depth):
                o.release()
        self._dynamic.clear()
        for obj in (self.fbo, self._color, self._depth):
            obj.release()
        if self.resolve_fbo is not self.fbo:
            self.resolve_fbo.release()
            self._resolve_color.release()
        for buf in (self._gbuf, self._edgebuf):
            for o in buf or ():
                o.release()
        self._gbuf = self._edgebuf = None


def toon_ramps(p: dict[str, Any]) -> dict[str, NDArray[np.float32]]:
    """The three toon ramps of resolved parameters ``p`` (defaults filled in from ``color``)."""
    c = np.asarray(p["color"], np.float32)
    diffuse = p["diffuse_ramp"]
    if diffuse is None:
        diffuse = np.stack([0.25 * c, 0.6 * c, c]).astype(np.float32)
    spec = p["specular_ramp"]
    if spec is None:
        spec = np.zeros((8, 3), np.float32)
        spec[-1] = 0.9
    edge = p["edge_ramp"]
    if edge is None:
        edge = np.ones((5, 3), np.float32)
        edge[0] = 0.05
    return {"diffuse_ramp": diffuse, "specular_ramp": spec, "edge_ramp": edge}
