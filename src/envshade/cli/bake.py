"""``envshade bake IN -o DIR``: SH, irradiance, specular mips, BRDF table, lights, manifest."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    @app.command()
    def bake(
        source: Annotated[Path, typer.Argument(help="Input environment map (.hdr/.exr/...).")],
        out: Annotated[Path, typer.Option("-o", "--out", help="Output folder.")] = Path("bake"),
        sh: Annotated[int, typer.Option("--sh", help="SH order of sh.json.")] = 2,
        sh_window: Annotated[
            str,
            typer.Option("--sh-window", help="SH window against ringing: none, hanning, lanczos."),
        ] = "none",
        irradiance: Annotated[
            int, typer.Option("--irradiance", help="Irradiance cube face size (0: off).")
        ] = 32,
        method: Annotated[
            str, typer.Option("--method", help="Irradiance method: fast, sh or brute.")
        ] = "fast",
        specular: Annotated[
            int, typer.Option("--specular", help="Specular cube face size, power of 2 (0: off).")
        ] = 256,
        mips: Annotated[
            int | None, typer.Option("--mips", help="Specular mips (default: down to 1x1).")
        ] = None,
        model: Annotated[
            str, typer.Option("--model", help="Specular lobe: ggx, phong or blinn.")
        ] = "ggx",
        lights: Annotated[
            int, typer.Option("--lights", help="Median-cut lights to extract (0: off).")
        ] = 0,
        lut: Annotated[int, typer.Option("--lut", help="BRDF table size (0: off).")] = 128,
        layout: Annotated[
            str, typer.Option("--layout", help="Cube layout: hcross, vcross, cube-faces, latlong.")
        ] = "hcross",
        fmt: Annotated[str, typer.Option("--format", help="Image format: exr or hdr.")] = "exr",
        scale: Annotated[
            str, typer.Option("--scale", help="Irradiance map stores radiance (E/pi) or E.")
        ] = "radiance",
        input_layout: Annotated[
            str,
            typer.Option("--input-layout", help="Layout of IN (default: from its aspect)."),
        ] = "auto",
        report: Annotated[
            bool, typer.Option("--report", help="Print errors vs brute force, write report.png.")
        ] = False,
    ) -> None:
        """Bake the lighting data an engine needs from one environment map."""
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        from ..errors import EnvshadeError
        from ..io import load_env
        from ..io.bakefiles import BAKE_FORMATS, BAKE_LAYOUTS, write_bake
        from ..light.bake import BakeOptions
        from ..light.bake import bake as run_bake
        from ..light.irradiance import irradiance_map

        if layout not in BAKE_LAYOUTS:
            raise EnvshadeError(
                f"--layout must be one of {', '.join(BAKE_LAYOUTS)}, got {layout!r}"
            )
        if fmt not in BAKE_FORMATS:
            raise EnvshadeError(f"--format must be one of {', '.join(BAKE_FORMATS)}, got {fmt!r}")
        opts = BakeOptions(
            sh_order=sh,
            irradiance=irradiance,
            method=method,
            specular=specular,
            mips=mips,
            model=model,
            lights=lights,
            lut=lut,
            scale=scale,
            report=report,
            specular_layout="latlong" if layout == "latlong" else "cube",
            sh_window=sh_window,
        )
        try:
            opts.validate()
        except ValueError as exc:
            raise EnvshadeError(str(exc)) from None
        if out.exists() and not out.is_dir():
            raise EnvshadeError(f"{out}: exists and is not a folder")
        t0 = time.perf_counter()
        env = load_env(source, layout=input_layout)
        console = Console(stderr=True)
        with Progress(
            TextColumn("{task.description:<28}"),
            BarColumn(),
            TextColumn("{task.percentage:>3.0f}%"),
            TimeElapsedColumn(),
            console=console,
            transient=False,
        ) as bar:
            tasks: dict[str, int] = {}

            def progress(name: str, done: int, total: int) -> None:
                if name not in tasks:
                    tasks[name] = bar.add_task(name, total=total)
                bar.update(tasks[name], completed=done, total=total)

            result = run_bake(env, opts, progress)
            ll = None
            if layout == "latlong" and irradiance:
                progress("irradiance (lat-long)", 0, 1)
                ll = irradiance_map(env, 2 * irradiance, method, "latlong", scale)
                progress("irradiance (lat-long)", 1, 1)
            progress("write", 0, 1)
            paths = write_bake(result, out, layout, fmt, str(source), ll, env)
            progress("write", 1, 1)
        if report:
            from ..light.bake import sh_advice

            size = result.brute.size if result.brute is not None else 0
            for name, e in result.errors.items():
                label = f"sh (order {sh}, window {sh_window})" if name == "sh" else name
                typer.echo(
                    f"{label} irradiance vs brute force ({size}^2 cube): "
                    f"mean {100 * e['mean']:.3f} %, max {100 * e['max']:.3f} %"
                )
            typer.echo(sh_advice(result.errors, sh_window))
        typer.echo(f"wrote {len(paths)} files to {out} in {time.perf_counter() - t0:.2f} s")
