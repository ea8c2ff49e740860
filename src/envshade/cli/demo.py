"""``envshade demo``: the teapot, a mirror, under the default environment."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    @app.command()
    def demo(
        out: Annotated[Path, typer.Option("-o", "--out", help="Output folder.")] = Path("out"),
    ) -> None:
        """Render the mirror teapot under the embedded studio environment."""
        from ..demo import render_demo

        t0 = time.perf_counter()
        paths = render_demo(out)
        for p in paths:
            typer.echo(f"wrote {p}")
        typer.echo(f"demo took {time.perf_counter() - t0:.2f} s")
