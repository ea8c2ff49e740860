"""Helpers of ``envshade tessellate --export``: the built-in teapot model, the export path."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import EnvshadeError

if TYPE_CHECKING:
    from ..io.surface_json import SurfaceModel


def builtin_model(src: Path) -> SurfaceModel | None:
    """The Utah teapot's 32 Bézier patches as one NURBS model when SRC is 'teapot' (and no
    file of that name exists); None otherwise (SRC is read as a file)."""
    if str(src) != "teapot" or src.exists():
        return None
    from ..geom.nurbs_shapes import teapot_nurbs
    from ..geom.trim import TrimmedSurface
    from ..io.surface_json import SurfaceModel

    return SurfaceModel([TrimmedSurface(s) for s in teapot_nurbs()])


def export_path(export: str | None, out: Path) -> Path | None:
    """``--export``: '3dm' / 'json' -> the mesh path with that suffix; a path is checked."""
    if export is None:
        return None
    if export.lower() in ("3dm", "json"):
        return out.with_suffix("." + export.lower())
    p = Path(export)
    if p.suffix.lower() not in (".3dm", ".json"):
        raise EnvshadeError(f"--export {export}: use a .3dm or .json path, or 3dm / json")
    return p
