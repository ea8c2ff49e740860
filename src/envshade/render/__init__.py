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

from .camera import Camera, look_at, orbit_camera, perspective
from .compose import composite_linear, parse_background
from .params import (
    SHADER_PARAMS,
    SHADERS,
    parse_env_intensity,
    parse_env_rotation,
    resolve_params,
)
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


def get_renderer(size: tuple[int, int] = (1024, 768), msaa: int = 4) -> Any:
    """A cached :class:`~envshade.render.gl.Renderer` for this size and MSAA level."""
    from .gl import Renderer

    key = (int(size[0]), int(size[1]), int(msaa))
    if key not in _RENDERERS:
        _RENDERERS[key] = Renderer((key[0], key[1]), key[2])
    return _RENDERERS[key]


class RenderedImage(np.ndarray):
    """A float32 linear image that Jupyter shows tone-mapped (ACES, sRGB).

    (H, W, 3) radiance, or (H, W, 4) premultiplied RGBA for a transparent background. With a
    background colour, ``coverage`` (H, W, 4) keeps the frame before the colour was laid
    under it, so the preview shows the colour exactly (the tone map is for radiance only).
    """

    exposure: float = 0.0
    coverage: NDArray[np.float32] | None = None
    background: Any = None

    def _repr_png_(self) -> bytes:
        import io

        from PIL import Image

        from .compose import display_pixels

        under = getattr(self, "background", None)
        rgba = getattr(self, "coverage", None)
        frame = np.asarray(self) if rgba is None else rgba
        buf = io.BytesIO()
        pix = display_pixels(frame, under, getattr(self, "exposure", 0.0), "aces")
        Image.fromarray(pix).save(buf, format="PNG")
        return buf.getvalue()


def _camera(camera: Any, scene: Scene, aspect: float) -> Camera | None:
    if camera is None or isinstance(camera, Camera):
        return camera
    vals = [float(x) for x in camera]
    if len(vals) not in (2, 3):
        raise ValueError("camera must be a Camera or (azimuth_deg, elevation_deg[, distance])")
    return scene.framing_camera(
        np.radians(vals[0]),
        np.radians(vals[1]),
        vals[2] if len(vals) == 3 else None,
        aspect=aspect,
    )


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
    env_rotate: Any = None,
    env_intensity: float | None = None,
) -> NDArray[np.float32]:
    """Render a Mesh or Scene under ``env`` (default: the scene's, else the embedded studio).

    shader : one of :data:`SHADERS` (for a Mesh); params : its parameters (see
    :data:`SHADER_PARAMS`); camera : a Camera, (azimuth, elevation[, distance]) in degrees
    around the scene's centre, or None to frame the scene; background : True or "env"
    (environment), False (black), a colour, or "none" (transparent: premultiplied RGBA
    (H, W, 4), alpha the covered fraction); env_rotate : YAW,PITCH,ROLL degrees (as
    ``convert --rotate``) and env_intensity : a radiance multiplier (default: the scene's);
    exposure only affects the Jupyter preview. Returns linear radiance (H, W, 3) float32.
    Repeated calls with the same mesh, environment and size reuse the context, buffers and
    textures.
    """
    from .scene import load_environment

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
    if background is True and sc is not None and sc.background is not None:
        bg = sc.background  # the scene file's choice
    else:
        bg = parse_background(background)
    rot = parse_env_rotation(env_rotate, "env_rotate")
    gain = None if env_intensity is None else parse_env_intensity(env_intensity, "env_intensity")
    drawn = "none" if isinstance(bg, tuple) else bg
    img = r.render(
        scene,
        env_map,
        cam,
        shader=shader,
        background=drawn,
        params=params,
        env_rotation=rot,
        env_intensity=gain,
    )
    if isinstance(bg, tuple):  # the colour under the frame; the preview keeps it exact
        out = composite_linear(img, bg).view(RenderedImage)
        out.coverage = img
        out.background = bg
    else:
        out = img.view(RenderedImage)
    out.exposure = float(exposure)
    return out


class _CallableModule(types.ModuleType):
    """Lets ``envshade.render(mesh, ...)`` call :func:`render` while the package stays a module."""

    def __call__(self, *args: Any, **kwargs: Any) -> NDArray[np.float32]:
        return render(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
