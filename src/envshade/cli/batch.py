"""``envshade batch bake|render``: many maps or frames on Dask (see docs/scale-out.md).

The options of ``envshade bake`` and ``envshade render`` are theirs (:mod:`._shared`), not
copies; the work is :func:`envshade.batch.bake_all` / :func:`envshade.batch.render_all`.
"""

from __future__ import annotations

import glob
import json
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer

from ..errors import EnvshadeError
from ._shared import with_options
from .bake import bake, bake_options
from .render import render

batch_app = typer.Typer(
    help="Bake many maps or render many frames on Dask (a local cluster or yours).",
)


@batch_app.callback(invoke_without_command=True)
def _batch(ctx: typer.Context) -> None:
    """Bake many maps or render many frames on Dask (a local cluster or yours)."""
    if ctx.invoked_subcommand is None:  # `envshade batch`: its help, like `envshade`
        typer.echo(ctx.get_help())
        raise typer.Exit()


Workers = Annotated[
    int | None,
    typer.Option("--workers", help="Worker processes of the local cluster (default: the CPUs)."),
]
Scheduler = Annotated[
    str | None,
    typer.Option("--scheduler", help="Address of a running Dask scheduler (tcp://HOST:8786)."),
]
ConnectTimeout = Annotated[
    float, typer.Option("--connect-timeout", help="Seconds to wait for --scheduler.")
]
Force = Annotated[bool, typer.Option("--force", help="Redo items whose outputs are up to date.")]
JsonOut = Annotated[bool, typer.Option("--json", help="Print the summary (batch.json) on stdout.")]


def expand_inputs(patterns: list[str], builtin: Iterable[str] = ()) -> list[str]:
    """Files named by ``patterns`` (globs expanded here, ``**`` recursively), in order,
    each once; a pattern matching no file is an error (names in ``builtin`` pass as they
    are)."""
    found: list[str] = []
    for pat in patterns:
        if glob.has_magic(pat):
            hits = sorted(p for p in glob.glob(pat, recursive=True) if Path(p).is_file())
        else:
            hits = [pat] if Path(pat).is_file() or pat in builtin else []
        if not hits:
            what = "matches no file" if glob.has_magic(pat) else "no such file"
            raise EnvshadeError(f"{pat}: {what}")
        found.extend(h for h in hits if h not in found)
    return found


@contextmanager
def _items_bar(label: str) -> Iterator[Callable[[int, int], None]]:
    """One progress bar across the items (drawn on a terminal only)."""
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

    from ._progress import progress_bar

    with progress_bar(
        TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn()
    ) as bar:
        task = bar.add_task(label, total=None)

        def tell(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        yield tell


def report(summary: dict[str, Any], json_out: bool, verb: str) -> None:
    """Print the summary (one line, or the JSON); failures one line each on stderr; exit 2
    if any item failed."""
    if json_out:
        typer.echo(json.dumps(summary, indent=1))
    c = summary["counts"]
    for it in summary["items"]:
        if it["status"] == "failed":
            typer.echo(f"envshade: error: {it['name']}: {it.get('error', 'failed')}", err=True)
    line = (
        f"{verb} {c['ok']}, skipped {c['skipped']} (up to date), failed {c['failed']} "
        f"of {len(summary['items'])} in {summary['seconds']:.1f} s on {summary['workers']} "
        f"workers; summary in {Path(summary['out']) / 'batch.json'}"
    )
    typer.echo(line, err=json_out)
    if c["failed"] or c["pending"]:
        raise typer.Exit(2)


@batch_app.command("bake")
@with_options(bake, exclude=("source", "out"))
def batch_bake(
    inputs: Annotated[list[str], typer.Argument(help="Maps, or quoted globs ('maps/**/*.hdr').")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output folder (OUT/NAME/ per map).")],
    workers: Workers = None,
    scheduler: Scheduler = None,
    connect_timeout: ConnectTimeout = 10.0,
    force: Force = False,
    json_out: JsonOut = False,
    **options: Any,
) -> None:
    """Bake many maps, one Dask task each, into OUT/NAME/ (the options of envshade bake)."""
    from ..batch import bake_all, bake_spec
    from ..batch.run import check_out, file_items

    opts = bake_options(options)
    bake_spec(**opts)  # bad options: one line before any cluster starts
    paths = expand_inputs(inputs)
    check_out(out)
    file_items(paths, out)
    with _items_bar(f"baking {len(paths)} maps") as tell:
        summary = bake_all(
            paths,
            out,
            workers=workers,
            scheduler=scheduler,
            force=force,
            progress=tell,
            connect_timeout=connect_timeout,
            **opts,
        )
    report(summary, json_out, "baked")


@batch_app.command("render")
@with_options(render, exclude=("out", "model", "scene", "turntable", "fps", "transfer"))
def batch_render(
    inputs: Annotated[
        list[str],
        typer.Argument(help="Scene .toml files, model files or built-in models; quoted globs."),
    ],
    out: Annotated[
        Path, typer.Option("-o", "--out", help="Output folder (OUT/NAME/frame_KKKK.*).")
    ],
    turntable: Annotated[
        int, typer.Option("--turntable", help="Frames around each model (0: one still).")
    ] = 0,
    frames: Annotated[
        str | None, typer.Option("--frames", help="A:B[:STEP]: which turntable frames.")
    ] = None,
    fmt: Annotated[
        str, typer.Option("--format", help="Frame files: png, jpg, exr, hdr or tif.")
    ] = "png",
    workers: Workers = None,
    scheduler: Scheduler = None,
    connect_timeout: ConnectTimeout = 10.0,
    force: Force = False,
    json_out: JsonOut = False,
    **options: Any,
) -> None:
    """Render frames of many models or scenes, one Dask task per frame (envshade render's
    options)."""
    from ..batch import render_all
    from ..batch.run import check_out
    from ..render.scene import MODELS

    sources = expand_inputs(inputs, builtin=MODELS)
    check_out(out)
    with _items_bar(f"rendering {len(sources)} inputs' frames") as tell:
        summary = render_all(
            sources,
            out,
            turntable=turntable,
            frames=frames,
            fmt=fmt,
            workers=workers,
            scheduler=scheduler,
            force=force,
            progress=tell,
            connect_timeout=connect_timeout,
            **options,
        )
    report(summary, json_out, "rendered")


def register(app: typer.Typer) -> None:
    app.add_typer(batch_app, name="batch")
