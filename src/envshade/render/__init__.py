"""Rendering: cameras, scenes, the shader registry and the moderngl renderer.

``envshade.render(mesh_or_scene, env=..., shader=..., size=..., camera=..., msaa=...)`` is
the plain function :func:`render` (:mod:`.api`); it returns linear radiance as a float32
(H, W, 3) array that displays itself in Jupyter (tone-mapped). The other names are imported
on first use (``from envshade.render import orbit_camera``), so ``import envshade`` stays
light. Note that ``envshade.render`` is the function: import names from the package with
``from envshade.render import ...``.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .api import get_renderer, render

if TYPE_CHECKING:
    from .camera import Camera, check_orbit, look_at, orbit_camera, perspective
    from .frame import MAX_EDGE, MSAA_LEVELS, check_frame, render_bytes
    from .image import RenderedImage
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
    from .shaders import SHADER_PARAMS, SHADERS, get_shader, resolve_params

#: Public name -> the submodule that defines it.
_LAZY = {
    "Camera": ".camera",
    "look_at": ".camera",
    "orbit_camera": ".camera",
    "perspective": ".camera",
    "check_orbit": ".camera",
    "MAX_EDGE": ".frame",
    "MSAA_LEVELS": ".frame",
    "check_frame": ".frame",
    "render_bytes": ".frame",
    "RenderedImage": ".image",
    "Material": ".scene",
    "Scene": ".scene",
    "SceneObject": ".scene",
    "fit_camera": ".scene",
    "load_model": ".scene",
    "load_scene": ".scene",
    "torus": ".scene",
    "transform_matrix": ".scene",
    "SHADERS": ".shaders",
    "SHADER_PARAMS": ".shaders",
    "get_shader": ".shaders",
    "resolve_params": ".shaders",
}

__all__ = [
    "Camera",
    "MAX_EDGE",
    "MSAA_LEVELS",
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
    "get_shader",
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


def __getattr__(name: str) -> Any:
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(where, __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
