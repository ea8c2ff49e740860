"""``envshade tessellate``: NURBS surfaces (JSON or Rhino .3dm) to an OBJ/PLY triangle mesh."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import typer

from ..errors import EnvshadeError


def register(app: typer.Typer) -> None:
    @app.command()
    def tessellate(
        src: Annotated[
            Path, typer.Argument(help="Surfaces: envshade surface .json or Rhino .3dm.")
        ],
        out: Annotated[Path, typer.Option("-o", "--out", help="Output mesh (.obj or .ply).")],
        tol: Annotated[
            float | None,
            typer.Option(help="Chordal tolerance in model units [default: 1e-3 x bbox diagonal]."),
        ] = None,
        max_angle: Annotated[
            float | None,
            typer.Option("--max-angle", help="Normal tolerance between neighbours, degrees."),
        ] = None,
    ) -> None:
        """Tessellate surfaces adaptively to a chordal tolerance and write a triangle mesh."""
        import numpy as np

        from ..geom.trim import tessellate_all
        from ..io.meshes import write_mesh

        if out.suffix.lower() not in (".obj", ".ply"):
            raise EnvshadeError(f"{out}: unsupported mesh format {out.suffix or '(none)'}; "
                                "use .obj or .ply")  # fmt: skip
        if tol is not None and not (math.isfinite(tol) and tol > 0):
            raise EnvshadeError(f"--tol must be a positive number, got {tol:g}")
        if max_angle is not None and not 0 < max_angle < 180:
            raise EnvshadeError(f"--max-angle must lie in (0, 180) degrees, got {max_angle:g}")
        ext = src.suffix.lower()
        if ext == ".json":
            from ..io.surface_json import read_surfaces

            model = read_surfaces(src)
        elif ext == ".3dm":
            from ..io.rhino import read_3dm

            model = read_3dm(src)
        else:
            raise EnvshadeError(f"{src}: unsupported surface format {ext or '(none)'}; "
                                "use .json or .3dm")  # fmt: skip
        if not model.surfaces:
            raise EnvshadeError(f"{src}: holds curves only; nothing to tessellate")
        pts = np.concatenate([t.surface.control_points.reshape(-1, 3) for t in model.surfaces])
        diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
        t_eff = tol if tol is not None else 1e-3 * max(diag, 1e-300)
        t0 = time.perf_counter()
        res = tessellate_all(
            model.surfaces, t_eff, None if max_angle is None else math.radians(max_angle)
        )
        dt = time.perf_counter() - t0
        write_mesh(out, res.mesh)
        typer.echo(
            f"wrote {out}: {res.mesh.n_vertices} vertices, {res.mesh.n_faces} triangles from "
            f"{len(model.surfaces)} surfaces in {dt:.2f} s"
        )
        line = f"chordal error {res.chordal_error:.3g} (tol {t_eff:.3g})"
        if max_angle is not None:
            line += f", max normal angle {math.degrees(res.max_normal_angle):.3g} deg"
        typer.echo(line)
