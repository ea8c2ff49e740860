"""The headless OpenGL context (EGL): Mesa llvmpipe on CPU-only machines, any GPU elsewhere."""

from __future__ import annotations

import functools
import os
import re
from importlib import resources
from typing import Any

from ...errors import EnvshadeError

__all__ = ["get_context", "load_shader", "GL_TEXTURE_CUBE_MAP_SEAMLESS"]

GL_TEXTURE_CUBE_MAP_SEAMLESS = 0x884F


@functools.lru_cache(maxsize=1)
def get_context() -> Any:
    """One shared standalone moderngl context (OpenGL >= 3.3 core, EGL, no window)."""
    import moderngl

    backend = os.environ.get("ENVSHADE_GL_BACKEND", "egl")
    try:
        ctx = moderngl.create_standalone_context(require=330, backend=backend)  # type: ignore[arg-type]
    except Exception as exc:  # moderngl raises plain Exception subclasses per backend
        raise EnvshadeError(
            f"cannot create a headless OpenGL context ({backend}): {exc}; on Debian/Ubuntu run "
            "'sudo apt-get install -y libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri'"
        ) from exc
    ctx.enable_direct(GL_TEXTURE_CUBE_MAP_SEAMLESS)
    return ctx


_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.MULTILINE)


@functools.cache
def load_shader(name: str) -> str:
    """Source of ``render/gl/shaders/NAME`` with ``#include "file.glsl"`` lines expanded."""
    root = resources.files("envshade.render.gl").joinpath("shaders")
    src = root.joinpath(name).read_text()

    def expand(m: re.Match[str]) -> str:
        return load_shader(m.group(1))

    return _INCLUDE.sub(expand, src)
