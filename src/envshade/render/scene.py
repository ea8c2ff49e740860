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
"""

from __future__ import annotations

import functools
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import as_int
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


def _vec(v: Any, n: int, what: str, path: Path) -> NDArray[np.float64]:
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise EnvshadeError(f"{path}: {what} must be numbers, got {v!r}") from None
    if a.size == 1 and n == 3 and what.endswith("scale"):
        a = np.repeat(a, 3)
    if a.size != n or not np.all(np.isfinite(a)):
        raise EnvshadeError(f"{path}: {what} needs {n} finite numbers, got {v!r}")
    return a


def _environment_keys(scene: Scene, env_sec: dict[str, Any], p: Path) -> None:
    """[environment] rotate (yaw, pitch, roll degrees), intensity and background."""
    bad_env = set(env_sec) - {"map", "layout", "rotate", "intensity", "background"}
    if bad_env:
        raise EnvshadeError(f"{p}: [environment]: unknown key(s) {', '.join(sorted(bad_env))}")
    scene.env_rotation = parse_env_rotation(env_sec.get("rotate"), f"{p}: [environment] rotate")
    scene.env_intensity = parse_env_intensity(
        env_sec.get("intensity", 1.0), f"{p}: [environment] intensity"
    )
    if "background" in env_sec:
        scene.background = parse_background(env_sec["background"], f"{p}: [environment] background")


def load_scene(path: str | Path, detail: int = 16) -> Scene:
    """Read a scene TOML file (see the module docstring); paths are relative to the file."""
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise EnvshadeError(f"{p}: no such scene file") from None
    except IsADirectoryError:
        raise EnvshadeError(f"{p}: is a directory (a scene file is expected)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise EnvshadeError(f"{p}: cannot read ({exc})") from exc
    except tomllib.TOMLDecodeError as exc:
        raise EnvshadeError(f"{p}: malformed TOML ({exc})") from exc
    known = {"environment", "camera", "object"}
    extra = set(doc) - known
    if extra:
        raise EnvshadeError(f"{p}: unknown section(s) {', '.join(sorted(extra))}")
    base = p.parent
    env_sec = doc.get("environment", {})
    if not isinstance(env_sec, dict):
        raise EnvshadeError(f"{p}: [environment] must be a table")
    env_spec = env_sec.get("map", "studio")
    if env_spec not in ("studio", "sky"):
        env_spec = base / str(env_spec)
    try:
        env = load_environment(env_spec, env_sec.get("layout", "auto"), option=_SCENE_LAYOUT)
    except EnvshadeError as exc:
        raise EnvshadeError(f"{p}: {exc}") from None
    objs = doc.get("object", [])
    if not isinstance(objs, list) or not objs:
        raise EnvshadeError(f"{p}: needs at least one [[object]] table")
    scene = Scene(env=env)
    _environment_keys(scene, env_sec, p)
    for k, o in enumerate(objs):
        where = f"object {k + 1}"
        if not isinstance(o, dict):
            raise EnvshadeError(f"{p}: {where} must be a table")
        bad = set(o) - {"model", "shader", "translate", "rotate", "scale", "params", "name"}
        if bad:
            raise EnvshadeError(f"{p}: {where}: unknown key(s) {', '.join(sorted(bad))}")
        if "model" not in o:
            raise EnvshadeError(f"{p}: {where} has no 'model'")
        model = str(o["model"])
        try:
            mesh = load_model(model if model in MODELS else base / model, detail)
        except EnvshadeError as exc:
            raise EnvshadeError(f"{p}: {where}: {exc}") from None
        shader = str(o.get("shader", "mirror"))
        if shader not in SHADERS:
            raise EnvshadeError(
                f"{p}: {where}: unknown shader {shader!r}: use one of {', '.join(SHADERS)}"
            )
        params = o.get("params", {})
        if not isinstance(params, dict):
            raise EnvshadeError(f"{p}: {where}: 'params' must be a table")
        m = transform_matrix(
            _vec(o.get("translate", [0, 0, 0]), 3, f"{where} translate", p),
            _vec(o.get("rotate", [0, 0, 0]), 3, f"{where} rotate", p),
            _vec(o.get("scale", 1.0), 3, f"{where} scale", p),
        )
        try:
            scene.add(mesh, shader, params, m, str(o.get("name", model)))
        except EnvshadeError as exc:
            raise EnvshadeError(f"{p}: {where}: {exc}") from None
    cam = doc.get("camera")
    if cam is not None:
        if not isinstance(cam, dict):
            raise EnvshadeError(f"{p}: [camera] must be a table")
        bad = set(cam) - {"azimuth", "elevation", "distance", "fov", "target"}
        if bad:
            raise EnvshadeError(f"{p}: [camera]: unknown key(s) {', '.join(sorted(bad))}")
        try:
            az = float(cam.get("azimuth", 25.0))
            el = float(cam.get("elevation", 18.0))
            dist = float(cam["distance"]) if "distance" in cam else None
            fov = float(cam.get("fov", 40.0))
        except (TypeError, ValueError):
            raise EnvshadeError(f"{p}: [camera] values must be numbers") from None
        tgt = _vec(cam["target"], 3, "camera target", p) if "target" in cam else None
        scene.camera = scene.framing_camera(
            np.radians(az), np.radians(el), dist, np.radians(fov), tgt
        )
    return scene
