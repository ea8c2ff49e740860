"""Surface model files by extension (.json envshade surfaces, .3dm Rhino) and their meshes.

``tessellate_file`` is what ``envshade tessellate`` (and a renderer loading ``--model``) runs:
read, pick the tolerance, tessellate every surface (see :func:`envshade.geom.trim.tessellate_all`).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import EnvshadeError
from ..geom.tessellate import Tessellation
from .surface_json import SurfaceModel
from .textfiles import require_file

__all__ = [
    "read_surface_model",
    "write_surface_model",
    "default_tolerance",
    "tessellate_file",
]


def read_surface_model(path: str | os.PathLike[str]) -> SurfaceModel:
    """Read surfaces from an envshade .json or a Rhino .3dm file (by extension)."""
    p = Path(path)
    if p.is_dir():
        require_file(p)  # "is a directory"
    ext = p.suffix.lower()
    if ext == ".json":
        from .surface_json import read_surfaces

        return read_surfaces(p)
    if ext == ".3dm":
        from .rhino import read_3dm

        return read_3dm(p)
    raise EnvshadeError(f"{p}: unsupported surface format {ext or '(none)'}; use .json or .3dm")


def write_surface_model(
    path: str | os.PathLike[str], model: SurfaceModel, check_only: bool = False
) -> Path:
    """Write surfaces and curves as envshade .json or Rhino .3dm (by extension), atomically.

    ``check_only``: raise what writing would refuse (format, rhino3dm, trims), write nothing.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if check_only:
        if ext == ".3dm":
            from .rhino import check_3dm_export

            check_3dm_export(p, model.surfaces, model.curves)
        if ext in (".3dm", ".json"):
            return p
    if ext == ".json":
        from .surface_json import write_surfaces

        return write_surfaces(p, model)
    if ext == ".3dm":
        from .rhino import write_3dm

        return write_3dm(p, model)
    raise EnvshadeError(f"{p}: unsupported surface format {ext or '(none)'}; use .json or .3dm")


def default_tolerance(model: SurfaceModel, fraction: float = 1e-3) -> float:
    """``fraction`` of the diagonal of the control points' bounding box (model units)."""
    pts = np.concatenate([t.surface.control_points.reshape(-1, 3) for t in model.surfaces])
    return fraction * max(float(np.linalg.norm(np.ptp(pts, axis=0))), 1e-300)


def tessellate_file(
    path: str | os.PathLike[str],
    tol: float | None = None,
    max_angle_deg: float | None = None,
    max_triangles: int | None = None,
    model: SurfaceModel | None = None,
) -> tuple[Tessellation, float, SurfaceModel]:
    """Read and tessellate a surface file: (result, tolerance used, model).

    tol : chordal tolerance in model units (default :func:`default_tolerance`);
    max_angle_deg : optional normal tolerance in degrees; max_triangles : triangle budget
    (default :data:`envshade.geom.tess_budget.DEFAULT_MAX_TRIANGLES`). Messages name the
    command-line options (``--tol`` ...); see :func:`envshade.geom.trim.tessellate_all`.
    model : surfaces already in memory (then ``path`` only names them in messages).
    """
    from ..geom.tess_budget import CLI, DEFAULT_MAX_TRIANGLES, check_control_nets
    from ..geom.trim import tessellate_all

    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise EnvshadeError(f"--tol must be a positive number, got {tol:g}")
    if max_angle_deg is not None and not 0 < max_angle_deg < 180:
        raise EnvshadeError(f"--max-angle must lie in (0, 180) degrees, got {max_angle_deg:g}")
    if max_triangles is not None and max_triangles < 1:
        raise EnvshadeError(f"--max-triangles must be at least 1, got {max_triangles}")
    if model is None:
        model = read_surface_model(path)
    if not model.surfaces:
        raise EnvshadeError(f"{path}: holds curves only; nothing to tessellate")
    check_control_nets([t.surface for t in model.surfaces])  # before sizes are computed
    t_eff = tol if tol is not None else default_tolerance(model)
    ang = None if max_angle_deg is None else math.radians(max_angle_deg)
    budget = DEFAULT_MAX_TRIANGLES if max_triangles is None else max_triangles
    res = tessellate_all(model.surfaces, t_eff, ang, budget, CLI)
    return res, t_eff, model
