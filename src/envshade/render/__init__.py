"""Rendering: cameras, scenes and the moderngl renderer, with a one-call :func:`render`.

``envshade.render(mesh_or_scene, env=..., shader=..., size=..., camera=..., msaa=...)`` returns
linear radiance as a float32 (H, W, 3) array that displays itself in Jupyter (tone-mapped).
"""

from __future__ import annotations

import sys
import types
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import EnvshadeError
from ..geom import Mesh
from ..limits import largest_fitting, memory_budget
from .camera import MAX_STOPS, Camera, check_orbit, look_at, orbit_camera, perspective
from .params import SHADER_PARAMS, SHADERS, resolve_params
from .scene import (
    Material,
    Scene,
    SceneObject,
    fit_camera,
    load_model,
    load_scene,
    torus,
    transform_matrix,
)

__all__ = [
    "Camera",
    "check_frame",
    "check_orbit",
    "render_bytes",
    "Material",
    "RenderedImage",
    "SHADERS",
    "SHADER_PARAMS",
    "Scene",
    "SceneObject",
    "fit_camera",
    "get_renderer",
    "load_model",
    "load_scene",
    "look_at",
    "orbit_camera",
    "perspective",
    "render",
    "resolve_params",
    "torus",
    "transform_matrix",
]

_RENDERERS: dict[tuple[int, int, int], Any] = {}


#: Largest image edge (OpenGL implementations allow 16384 at least on current hardware).
MAX_EDGE = 16384
#: MSAA sample counts OpenGL accepts (0 and 1: off); more than the driver's maximum is clamped.
MSAA_LEVELS = (0, 1, 2, 4, 8, 16, 32, 64)


def render_bytes(width: int, height: int, msaa: int) -> float:
    """Peak bytes of a frame: measured 91 and 166 bytes per pixel at 2048 x 2048 with MSAA
    off and 4 (framebuffers, read-back, tone mapping), rounded up to 100 + 32 per sample."""
    return float(width) * height * (100 + 32 * max(1, msaa))


def check_frame(size: Any, msaa: Any) -> tuple[int, int, int]:
    """(width, height, msaa) checked: whole numbers, edges in 1..MAX_EDGE, msaa one of
    MSAA_LEVELS, and the frame within the memory budget (refused before any GL work)."""
    from ..checks import as_int
    from ..limits import check_memory

    if isinstance(size, str | bytes) or not hasattr(size, "__len__") or len(size) != 2:
        raise TypeError(f"size must be (width, height), not {size!r}")
    w = as_int("width", size[0], lo=1, hi=MAX_EDGE)
    h = as_int("height", size[1], lo=1, hi=MAX_EDGE)
    m = as_int("msaa", msaa, lo=0)
    if m not in MSAA_LEVELS:
        raise EnvshadeError(f"msaa must be one of {', '.join(map(str, MSAA_LEVELS))}, got {m}")
    fit = [k for k in MSAA_LEVELS if render_bytes(w, h, k) <= memory_budget()]
    check_memory(
        render_bytes(w, h, m),
        f"a {w}x{h} frame with msaa {m}",
        option="msaa" if fit else f"at msaa {m}, a square frame edge of",
        largest=max(fit) if fit else largest_fitting(lambda e: render_bytes(e, e, m)),
    )
    return w, h, m


def get_renderer(size: tuple[int, int] = (1024, 768), msaa: int = 4) -> Any:
    """A cached :class:`~envshade.render.gl.Renderer` for this size and MSAA level."""
    from .gl import Renderer

    key = check_frame(size, msaa)
    if key not in _RENDERERS:
        _RENDERERS[key] = Renderer((key[0], key[1]), key[2])
    return _RENDERERS[key]


class RenderedImage(np.ndarray):
    """A float32 (H, W, 3) linear image that Jupyter shows tone-mapped (ACES, sRGB)."""

    exposure: float = 0.0

    def _repr_png_(self) -> bytes:
        from .._imaging import png_bytes, tonemap

        return png_bytes(tonemap(np.asarray(self), getattr(self, "exposure", 0.0), "aces"))


def _camera(camera: Any, scene: Scene, aspect: float) -> Camera | None:
    if camera is None or isinstance(camera, Camera):
        return camera
    if isinstance(camera, str | bytes) or not hasattr(camera, "__len__"):
        raise TypeError("camera must be a Camera or (azimuth_deg, elevation_deg[, distance])")
    if len(camera) not in (2, 3):
        raise EnvshadeError("camera must be a Camera or (azimuth_deg, elevation_deg[, distance])")
    az, el, dist = check_orbit(*camera)
    return scene.framing_camera(np.radians(az), np.radians(el), dist, aspect=aspect)


def render(
    scene: Any,
    env: Any = None,
    shader: str = "mirror",
    size: tuple[int, int] = (1024, 768),
    camera: Any = None,
    msaa: int = 4,
    background: Any = True,
    params: dict[str, Any] | None = None,
    exposure: float = 0.0,
) -> NDArray[np.float32]:
    """Render a Mesh or Scene under ``env`` (default: the scene's, else the embedded studio).

    shader : one of :data:`SHADERS` (for a Mesh); params : its parameters (see
    :data:`SHADER_PARAMS`); camera : a Camera, (azimuth, elevation[, distance]) in degrees
    around the scene's centre, or None to frame the scene; background : True (environment),
    False (black) or a colour; exposure only affects the Jupyter preview. Returns linear
    radiance (H, W, 3) float32. Repeated calls with the same mesh, environment and size reuse
    the context, buffers and textures.
    """
    from ..checks import as_float
    from .scene import load_environment

    exposure = as_float("exposure", exposure, lo=-MAX_STOPS, hi=MAX_STOPS)
    if scene is not None and not isinstance(scene, Mesh | Scene):
        raise TypeError(f"scene must be a Mesh or a Scene, not {type(scene).__name__}")
    if not isinstance(shader, str):
        raise TypeError(f"shader must be one of {', '.join(SHADERS)}, not {type(shader).__name__}")
    if shader not in SHADERS:
        raise EnvshadeError(f"unknown shader {shader!r}: use one of {', '.join(SHADERS)}")
    if params is not None and not isinstance(params, dict):
        raise TypeError(f"params must be a dict of shader parameters, not {type(params).__name__}")
    size = check_frame(size, msaa)[:2]
    r = get_renderer(size, msaa)
    sc = scene if isinstance(scene, Scene) else None
    env_map = load_environment(env if env is not None else (sc.env if sc else None))
    if isinstance(scene, Scene):
        frame = scene
        cam = _camera(camera, scene, size[0] / size[1]) or scene.camera
    else:
        frame = Scene([SceneObject(scene)] if scene is not None else [])
        cam = _camera(camera, frame, size[0] / size[1])
    if cam is None:
        cam = frame.framing_camera(aspect=size[0] / size[1])
    img = r.render(scene, env_map, cam, shader=shader, background=background, params=params)
    out = img.view(RenderedImage)
    out.exposure = float(exposure)
    return out


class _CallableModule(types.ModuleType):
    """Lets ``envshade.render(mesh, ...)`` call :func:`render` while the package stays a module."""

    def __call__(self, *args: Any, **kwargs: Any) -> NDArray[np.float32]:
        return render(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
