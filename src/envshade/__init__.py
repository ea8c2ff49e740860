"""envshade: environment maps, image-based lighting, shading and curved surfaces.

The names below are imported on first use (PEP 562), so that ``import envshade`` and the
``envshade`` command load only the parts they need (a conversion needs neither the renderer
nor the surface modules: about 0.2 s less start-up here).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .allocator import tune_malloc
from .errors import EnvshadeError
from .render import render  # the plain function (the package loads its parts on first use)

__version__ = "0.1.0"

tune_malloc()  # (glibc keeps plan-building temporaries in its heap: envshade.allocator)

if TYPE_CHECKING:
    from .geom import Mesh, teapot, teapot_patches
    from .io import load_env, read_image, read_mesh, save_env, write_image, write_mesh
    from .render.web import view

#: Public name -> the submodule that defines it ("" for the submodule of that name).
_LAZY = {
    "Mesh": ".geom",
    "teapot": ".geom",
    "teapot_patches": ".geom",
    "load_env": ".io",
    "read_image": ".io",
    "read_mesh": ".io",
    "save_env": ".io",
    "write_image": ".io",
    "write_mesh": ".io",
    "view": ".render.web",
}

__all__ = [
    "EnvshadeError",
    "Mesh",
    "__version__",
    "load_env",
    "read_image",
    "read_mesh",
    "render",
    "save_env",
    "teapot",
    "teapot_patches",
    "view",
    "write_image",
    "write_mesh",
]


def __getattr__(name: str) -> Any:
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    if where:
        value = getattr(importlib.import_module(where, __name__), name)
    else:
        value = importlib.import_module(f".{name}", __name__)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
