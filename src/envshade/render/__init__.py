"""Rendering: cameras and the moderngl renderer, with a one-call :func:`render`."""

from __future__ import annotations

import sys
import types
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .camera import Camera, look_at, orbit_camera, perspective

__all__ = ["Camera", "look_at", "orbit_camera", "perspective", "render", "get_renderer"]

_RENDERERS: dict[tuple[int, int, int], Any] = {}


def get_renderer(size: tuple[int, int] = (1024, 768), msaa: int = 4) -> Any:
    """A cached :class:`~envshade.render.gl.Renderer` for this size and MSAA level."""
    from .gl import Renderer

    key = (int(size[0]), int(size[1]), int(msaa))
    if key not in _RENDERERS:
        _RENDERERS[key] = Renderer((key[0], key[1]), key[2])
    return _RENDERERS[key]


def render(
    mesh: Any,
    env: Any = None,
    shader: str = "mirror",
    size: tuple[int, int] = (1024, 768),
    camera: Camera | None = None,
    msaa: int = 4,
    background: bool = True,
) -> NDArray[np.float32]:
    """Render ``mesh`` under ``env`` (default: the embedded studio) to linear RGB (H, W, 3).

    Repeated calls with the same mesh, environment and size reuse the context, buffers and
    cube texture.
    """
    if env is None:
        from ..io.envfiles import load_env

        env = load_env()
    cam = camera if camera is not None else orbit_camera(0.0, 0.0, 5.0)
    return get_renderer(size, msaa).render(mesh, env, cam, shader=shader, background=background)


class _CallableModule(types.ModuleType):
    """Lets ``envshade.render(mesh, ...)`` call :func:`render` while the package stays a module."""

    def __call__(self, *args: Any, **kwargs: Any) -> NDArray[np.float32]:
        return render(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
