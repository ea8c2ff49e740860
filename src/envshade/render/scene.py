"""Scenes: several objects (mesh, transform, material), an environment and a camera.

A scene file is TOML::

    [environment]
    map = "studio"          # a file path (relative to the scene file), "studio" or "sky"
    layout = "mirrorball"   # optional: the map file's layout when the file records none
    rotate = [0.0, 0.0, 0.0]   # optional: yaw, pitch, roll in degrees (as convert --rotate)
    intensity = 1.0            # optional: multiplies the environment's radiance
    background = "env"         # optional: env, none (transparent) or a colour
    [camera]
    azimuth = 25.0          # degrees; 0, 0 is on +Z looking at the target, + toward +X
    elevation = 18.0
    distance = 8.0
    fov = 40.0
    target = [0.0, 1.4, 0.0]   # optional; default: the centre of the scene's bounds
    [[object]]
    model = "teapot"        # teapot | sphere | torus | a .obj/.ply/.gltf/.glb path
    shader = "mirror"
    translate = [0.0, 0.0, 0.0]
    rotate = [0.0, 0.0, 0.0]   # degrees about X, then Y, then Z
    scale = 1.0                # or [sx, sy, sz]
    [object.params]
    tint = [1.0, 0.9, 0.8]
    dynamic = 1                # mirror/glass: reflect the other objects (dynamic cube map)

Every key is checked against :data:`SCENE_KEYS` (and shader parameters against
:data:`~envshade.render.params.SHADER_PARAMS`): unknown keys, booleans or strings where numbers
belong, NaN/Inf and values out of range are errors naming the file and the key. File paths
(the map, models, ramp images) are relative to the scene file and must stay inside its folder,
symlinks resolved, unless ``allow_outside_paths`` (``--allow-outside-paths``) is given.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_float, as_int
from ..envmap import EnvMap
from ..errors import EnvshadeError
from ..geom import Mesh, teapot, torus, uv_sphere
from ..limits import check_memory
from .camera import Camera, orbit_camera
from .compose import parse_background
from .params import parse_env_intensity, parse_env_rotation
from .shaders import SHADERS, resolve_params

__all__ = [
    "Material",
    "SceneObject",
    "Scene",
    "load_scene",
    "SCENE_KEYS",
    "Key",
    "load_model",
    "load_environment",
    "transform_matrix",
    "torus",
    "fit_camera",
    "MODELS",
]

MODELS = ("teapot", "sphere", "torus")


@dataclass(frozen=True)
class Material:
    """A shader name and its parameters (validated by :func:`~envshade.render.params`)."""

    shader: str = "mirror"
    params: dict[str, Any] = field(default_factory=dict)

    def resolved(self) -> dict[str, Any]:
        return resolve_params(self.shader, self.params)


@dataclass(eq=False)
class SceneObject:
    """One mesh placed by a 4x4 ``transform`` (object to world) with a material."""

    mesh: Mesh
    material: Material = field(default_factory=Material)
    transform: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    name: str = ""

    def world_bounds(self) -> NDArray[np.float64]:
        """(2, 3) world-space box of the transformed corners of the mesh bounds."""
        b = self.mesh.bounds()
        corners = np.array(
            [[b[i, 0], b[j, 1], b[k, 2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)]
        )
        w = corners @ self.transform[:3, :3].T + self.transform[:3, 3]
        return np.stack([w.min(0), w.max(0)])

    def centre(self) -> NDArray[np.float64]:
        return self.world_bounds().mean(0)


@dataclass(eq=False)
class Scene:
    """Objects, an optional environment (default studio) and an optional camera.

    env_rotation : (3, 3) or None, turns the environment (radiance from d moves to R d, as
    ``convert --rotate``); env_intensity : multiplies its radiance; background : "env",
    "none" (transparent), a linear colour, or None (the caller's choice).
    """

    objects: list[SceneObject] = field(default_factory=list)
    env: EnvMap | None = None
    camera: Camera | None = None
    env_rotation: NDArray[np.float64] | None = None
    env_intensity: float = 1.0
    background: Any = None

    def bounds(self) -> NDArray[np.float64]:
        if not self.objects:
            return np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
        b = np.stack([o.world_bounds() for o in self.objects])
        return np.stack([b[:, 0].min(0), b[:, 1].max(0)])

    def radius(self, centre: ArrayLike) -> float:
        """Largest distance of any (transformed) vertex from ``centre``."""
        c = np.asarray(centre, float)
        r = 0.0
        for o in self.objects:  # one vectorized pass per object
            v = o.mesh.vertices @ o.transform[:3, :3].T + o.transform[:3, 3]
            r = max(r, float(np.sqrt(((v - c) ** 2).sum(1).max())))
        return r or 1.0

    def framing_camera(
        self,
        azimuth: float = np.radians(25.0),
        elevation: float = np.radians(18.0),
        distance: float | None = None,
        fov_y: float = np.radians(40.0),
        target: ArrayLike | None = None,
        aspect: float = 4.0 / 3.0,
    ) -> Camera:
        """Orbit camera (radians) around ``target`` (default: bounds centre) framing the scene."""
        b = self.bounds()
        t = b.mean(0) if target is None else np.asarray(target, float)
        rad = self.radius(t) if distance is None else None
        return fit_camera(b, azimuth, elevation, distance, fov_y, t, aspect, rad)

    def add(
        self,
        mesh: Mesh,
        shader: str = "mirror",
        params: dict[str, Any] | None = None,
        transform: ArrayLike | None = None,
        name: str = "",
    ) -> SceneObject:
        """Append an object (the parameters are validated now); returns it."""
        mat = Material(shader, dict(params or {}))
        mat.resolved()
        t = np.eye(4) if transform is None else np.asarray(transform, np.float64)
        obj = SceneObject(mesh, mat, t, name)
        self.objects.append(obj)
        return obj


@functools.lru_cache(maxsize=8)
def _builtin(name: str, detail: int) -> Mesh:
    if name == "teapot":
        return teapot(detail)
    if name == "sphere":
        return uv_sphere(1.0, 4 * detail, 8 * detail)
    return torus(1.0, 0.35, 6 * detail, 3 * detail)


#: Triangles per detail^2 of the built-in models, and bytes per triangle built and drawn
#: (about 200 to build, measured 160-165 for the teapot; the GL buffers about 130 more).
_TRIANGLES = {"teapot": 64, "sphere": 64, "torus": 36}
_DRAWN_BYTES = 350


def check_detail(model: str, detail: Any) -> int:
    """``detail`` of a built-in model: a whole number >= 1 whose mesh fits the memory budget."""
    d = as_int("detail", detail, lo=1)
    per = _TRIANGLES[model] * _DRAWN_BYTES

    check_memory(
        per * float(d) ** 2,
        f"the {model} at detail {d} ({_TRIANGLES[model] * d * d} triangles)",
        option="detail",
        estimate_of=lambda k: per * float(k) ** 2,
    )
    return d


def load_model(model: str | Path | Mesh, detail: int = 16) -> Mesh:
    """A Mesh: passed through, a built-in name (teapot, sphere, torus) or a mesh file.

    Files: .obj and .ply through :mod:`envshade.io`, .gltf and .glb through trimesh.
    """
    if isinstance(model, Mesh):
        return model
    s = str(model)
    if s in MODELS:
        return _builtin(s, check_detail(s, detail))
    p = Path(s)
    ext = p.suffix.lower()
    if not p.exists():
        raise EnvshadeError(f"{p}: no such model file (built-in models: {', '.join(MODELS)})")
    if p.is_dir():
        raise EnvshadeError(f"{p}: is a directory (a model file is expected)")
    if ext in (".gltf", ".glb"):
        from ..io.gltf import read_gltf

        return read_gltf(p)
    if ext in (".obj", ".ply"):
        from ..io import read_mesh

        try:
            mesh = read_mesh(p)
        except EnvshadeError as exc:
            if str(p) in str(exc):
                raise
            raise EnvshadeError(f"{p}: {exc}") from None
        except Exception as exc:  # malformed files raise assorted parser errors
            raise EnvshadeError(f"{p}: not a readable mesh ({exc})") from exc
        if mesh.n_faces == 0:
            raise EnvshadeError(f"{p}: the mesh has no faces")
        return mesh
    raise EnvshadeError(
        f"{p}: unsupported model format {ext or '(none)'}; use .obj .ply .gltf .glb"
    )


#: Environments named instead of read from a file.
MAPS = ("studio", "sky")
#: How errors name the ``layout`` key of a scene file's ``[environment]``.
_SCENE_LAYOUT = "[environment] layout"


def load_environment(
    spec: str | Path | EnvMap | None, layout: str = "auto", *, option: str = "layout="
) -> EnvMap:
    """An EnvMap: passed through, ``None``/"studio" (embedded), "sky" (procedural) or a file.

    layout : hint for a file that records no layout (:func:`envshade.io.load_env`); ``option``
        is how error messages name it.
    """
    from ..io import load_env

    if layout != "auto" and (spec is None or isinstance(spec, EnvMap) or str(spec) in MAPS):
        what = "an EnvMap" if isinstance(spec, EnvMap) else repr(str(spec or "studio"))
        raise EnvshadeError(f"{option.rstrip('= ')} applies to an environment file, not {what}")
    if isinstance(spec, EnvMap):
        return spec
    if spec is None or str(spec) == "studio":
        return load_env()
    if str(spec) == "sky":
        import importlib

        for mod in ("envshade.envmap", "envshade.envmap.procedural"):
            try:
                fn = getattr(importlib.import_module(mod), "sky", None)
            except ImportError:
                fn = None
            if callable(fn):
                return fn()  # type: ignore[no-any-return]
        raise EnvshadeError("the procedural 'sky' environment is not available in this build")
    p = Path(spec)
    if not p.exists():
        raise EnvshadeError(f"{p}: no such environment file (or use 'studio' or 'sky')")
    return load_env(p, layout, option=option)


def transform_matrix(
    translate: ArrayLike = (0.0, 0.0, 0.0),
    rotate_deg: ArrayLike = (0.0, 0.0, 0.0),
    scale: ArrayLike = 1.0,
) -> NDArray[np.float64]:
    """4x4 T R S with R = Rz Ry Rx (rotation about X first), angles in degrees."""
    ax, ay, az = np.radians(np.asarray(rotate_deg, float).reshape(3))
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    s = np.broadcast_to(np.asarray(scale, float), (3,))
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx @ np.diag(s)
    m[:3, 3] = np.asarray(translate, float).reshape(3)
    return m


def fit_camera(
    bounds: ArrayLike,
    azimuth: float = np.radians(25.0),
    elevation: float = np.radians(18.0),
    distance: float | None = None,
    fov_y: float = np.radians(40.0),
    target: ArrayLike | None = None,
    aspect: float = 4.0 / 3.0,
    radius: float | None = None,
) -> Camera:
    """Orbit camera around ``target`` (default: the box centre) that frames the box.

    radius : of the bounding sphere about the target (default: half the box diagonal).
    """
    b = np.asarray(bounds, float)
    t = b.mean(0) if target is None else np.asarray(target, float)
    if distance is None:
        if radius is None:
            radius = 0.5 * float(np.linalg.norm(b[1] - b[0]))
        half = min(fov_y, 2 * np.arctan(np.tan(fov_y / 2) * aspect)) / 2
        distance = 1.05 * radius / np.sin(half)
    return orbit_camera(azimuth, elevation, float(distance), target=t, fov_y=fov_y)


@dataclass(frozen=True)
class Key:
    """What one scene-file key may hold.

    kind : ``float`` (a finite number in [lo, hi], ``lo_open``: strictly above lo), ``vec3``
           (3 finite numbers, each in [lo, hi]), ``scale`` (one number or 3, each in [lo, hi]),
           ``str``, ``path`` (a string naming a file, relative to the scene file), ``table``,
           ``raw`` (passed on to the parser that owns the value).
    """

    kind: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False


#: Every key a scene file may hold, by section; anything else is an error. Ranges: angles in
#: degrees; the camera's distance must be positive; scales are positive (a mirror image would
#: turn the faces inside out), within 1e-6..1e6.
SCENE_KEYS: dict[str, dict[str, Key]] = {
    "environment": {
        "map": Key("path"),
        "layout": Key("str"),
        # checked by the renderer's own parsers (render.params, render.compose):
        "rotate": Key("raw"),
        "intensity": Key("raw"),
        "background": Key("raw"),
    },
    "camera": {
        "azimuth": Key("float", -360.0, 360.0),
        "elevation": Key("float", -90.0, 90.0),
        "distance": Key("float", 0.0, 1e12, lo_open=True),
        "fov": Key("float", 0.0, 179.0, lo_open=True, hi_open=True),
        "target": Key("vec3", -1e12, 1e12),
    },
    "object": {
        "model": Key("path"),
        "shader": Key("str"),
        "name": Key("str"),
        "translate": Key("vec3", -1e12, 1e12),
        "rotate": Key("vec3", -360.0, 360.0),
        "scale": Key("scale", 1e-6, 1e6),
        "params": Key("table"),
    },
}
#: Names that are not files, per path key.
_NAMES = {"map": ("studio", "sky"), "model": MODELS}


@dataclass(frozen=True)
class _Ctx:
    """The scene file being read: its path (for messages), folder and path policy."""

    path: Path
    base: Path
    allow_outside: bool

    def fail(self, what: str) -> EnvshadeError:
        return EnvshadeError(f"{self.path}: {what}")


def scene_path(value: str, ctx: _Ctx, what: str) -> Path:
    """``value`` relative to the scene's folder; it must stay inside that folder after
    symlinks are resolved (absolute paths and ``..`` included) unless outside paths are allowed.
    """
    full = ctx.base / value
    _inside(full, value, ctx, what)
    return full


def _inside(full: Path, value: str, ctx: _Ctx, what: str) -> None:
    if ctx.allow_outside:
        return
    root = ctx.base.resolve()
    try:
        real = full.resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise ctx.fail(f"{what} {value!r}: cannot resolve ({exc})") from None
    if not real.is_relative_to(root):
        raise ctx.fail(
            f"{what} {value!r} leads outside the scene's folder {root} (to {real}); "
            "pass --allow-outside-paths to allow it"
        )


def _environment_keys(scene: Scene, env_sec: dict[str, Any], p: Path) -> None:
    """[environment] rotate (yaw, pitch, roll degrees), intensity and background (their keys
    are checked against SCENE_KEYS first)."""
    scene.env_rotation = parse_env_rotation(env_sec.get("rotate"), f"{p}: [environment] rotate")
    scene.env_intensity = parse_env_intensity(
        env_sec.get("intensity", 1.0), f"{p}: [environment] intensity"
    )
    if "background" in env_sec:
        scene.background = parse_background(env_sec["background"], f"{p}: [environment] background")


def _gltf_uris_inside(path: Path, ctx: _Ctx, what: str) -> None:
    """A .gltf names its buffers and images by URI relative to itself: they must stay inside
    the scene's folder too (embedded ``data:`` URIs are fine)."""
    if ctx.allow_outside or path.suffix.lower() != ".gltf" or not path.is_file():
        return
    from ..io.gltf import gltf_uris

    for section, uri in gltf_uris(path):
        _inside(path.parent / unquote(uri), uri, ctx, f"{what} {section} uri")


def _check_value(key: Key, value: Any, what: str, ctx: _Ctx) -> Any:
    """The checked (and converted) value of one key."""
    if key.kind == "raw":
        return value
    if key.kind in ("str", "path"):
        if not isinstance(value, str):
            raise ctx.fail(f"{what} must be a string, got {value!r}")
        return value
    if key.kind == "table":
        if not isinstance(value, dict):
            raise ctx.fail(f"{what} must be a table")
        return value

    def num(name: str, x: Any) -> float:
        return as_float(name, x, lo=key.lo, hi=key.hi, lo_open=key.lo_open, hi_open=key.hi_open)

    try:
        if key.kind == "float":
            return num(what, value)
        items = value if isinstance(value, list) else [value]
        if key.kind == "scale" and len(items) == 1:
            items = items * 3
        if len(items) != 3:
            raise EnvshadeError(f"{what} needs 3 numbers, got {value!r}")
        return np.array([num(f"{what}[{i}]", x) for i, x in enumerate(items)])
    except (EnvshadeError, TypeError) as exc:
        raise ctx.fail(str(exc)) from None


def _section(table: Any, section: str, what: str, ctx: _Ctx) -> dict[str, Any]:
    """A table's keys checked against SCENE_KEYS[section]; returns the converted values."""
    if not isinstance(table, dict):
        raise ctx.fail(f"{what} must be a table")
    spec = SCENE_KEYS[section]
    bad = sorted(set(table) - set(spec))
    if bad:
        raise ctx.fail(f"{what}: unknown key(s) {', '.join(bad)} (allowed: {', '.join(spec)})")
    return {k: _check_value(spec[k], v, f"{what} {k}", ctx) for k, v in table.items()}


def _ramp_paths(params: dict[str, Any], shader: str, what: str, ctx: _Ctx) -> dict[str, Any]:
    """Ramp parameters that name an image file: relative to the scene, inside its folder."""
    from ..io.images import IMAGE_EXTENSIONS
    from .params import SHADER_PARAMS

    out = dict(params)
    for k, v in params.items():
        spec = SHADER_PARAMS.get(shader, {}).get(k)
        if spec is not None and spec.kind == "ramp" and isinstance(v, str):
            if Path(v).suffix.lower() in IMAGE_EXTENSIONS:
                out[k] = str(scene_path(v, ctx, f"{what} params {k}"))
    return out


def _load_object(o: Any, k: int, ctx: _Ctx, scene: Scene, detail: int) -> None:
    where = f"[[object]] {k + 1}"
    vals = _section(o, "object", where, ctx)
    if "model" not in vals:
        raise ctx.fail(f"{where} has no 'model'")
    model = vals["model"]
    src = model if model in MODELS else scene_path(model, ctx, f"{where} model")
    if isinstance(src, Path):
        _gltf_uris_inside(src, ctx, f"{where} model {model!r}:")
    try:
        mesh = load_model(src, detail)
    except EnvshadeError as exc:
        raise ctx.fail(f"{where}: {exc}") from None
    shader = vals.get("shader", "mirror")
    if shader not in SHADERS:
        raise ctx.fail(f"{where}: unknown shader {shader!r}: use one of {', '.join(SHADERS)}")
    params = _ramp_paths(vals.get("params", {}), shader, where, ctx)
    m = transform_matrix(
        vals.get("translate", np.zeros(3)), vals.get("rotate", np.zeros(3)), vals.get("scale", 1.0)
    )
    try:
        scene.add(mesh, shader, params, m, vals.get("name", model))
    except EnvshadeError as exc:
        raise ctx.fail(f"{where}: {exc}") from None


def load_scene(path: str | Path, detail: int = 16, *, allow_outside_paths: bool = False) -> Scene:
    """Read a scene TOML file (see the module docstring and :data:`SCENE_KEYS`).

    Every key is checked (unknown keys, booleans or strings for numbers, NaN/Inf and values out
    of range are one-line errors naming the file and the key). Paths are relative to the scene
    file and must stay inside its folder (symlinks resolved) unless ``allow_outside_paths``.
    """
    from ..io.textfiles import read_toml

    p = Path(path)
    doc = read_toml(p, "scene file")
    ctx = _Ctx(p, p.parent, allow_outside_paths)
    extra = set(doc) - set(SCENE_KEYS)
    if extra:
        raise ctx.fail(
            f"unknown section(s) {', '.join(sorted(extra))} (allowed: {', '.join(SCENE_KEYS)})"
        )
    env = _section(doc.get("environment", {}), "environment", "[environment]", ctx)
    cam = _section(doc.get("camera", {}), "camera", "[camera]", ctx) if "camera" in doc else None
    objs = doc.get("object", [])
    if not isinstance(objs, list) or not objs:
        raise ctx.fail("needs at least one [[object]] table")
    env_spec: str | Path = env.get("map", "studio")
    if env_spec not in _NAMES["map"]:
        env_spec = scene_path(str(env_spec), ctx, "[environment] map")
    try:
        env_map = load_environment(env_spec, env.get("layout", "auto"), option=_SCENE_LAYOUT)
        scene = Scene(env=env_map)
    except EnvshadeError as exc:
        raise ctx.fail(f"[environment] map: {exc}") from None
    _environment_keys(scene, env, p)
    for k, o in enumerate(objs):
        _load_object(o, k, ctx, scene, detail)
    if cam is not None:
        scene.camera = scene.framing_camera(
            np.radians(cam.get("azimuth", 25.0)),
            np.radians(cam.get("elevation", 18.0)),
            cam.get("distance"),
            np.radians(cam.get("fov", 40.0)),
            cam.get("target"),
        )
    return scene
