"""The ``envshade`` command: parses arguments, calls the library, formats errors.

Every sub-command lives in a module of this package that defines ``register(app)``; they are
discovered at start-up, so adding a command touches only its own module. User mistakes
(:class:`~envshade.errors.EnvshadeError`, bad options) print one line and exit with code 2.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

from .. import __version__
from ..errors import EnvshadeError

app = typer.Typer(
    name="envshade",
    help="Environment maps, image-based lighting, shading and curved surfaces.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"envshade {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Environment maps, image-based lighting, shading and curved surfaces."""


def _register_all() -> None:
    from .. import cli as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if info.name in ("main", "__main__") or info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{pkg.__name__}.{info.name}")
        reg = getattr(mod, "register", None)
        if reg is not None:
            reg(app)


_register_all()


def fail(message: str) -> None:
    """Print one error line and exit 2."""
    print(f"envshade: error: {message}", file=sys.stderr)
    sys.exit(2)


def _one_line(text: str) -> str:
    return " ".join(text.split())


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the app; user errors become one line on stderr and exit code 2."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        args = ["--help"]
    try:
        rc = app(args=args, standalone_mode=False, prog_name="envshade")
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except typer.Abort:
        fail("aborted")
    except EnvshadeError as exc:
        fail(_one_line(str(exc)))
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        fail(f"{exc.filename}: {exc.strerror}")
    except Exception as exc:
        # Click's usage errors (vendored by typer) carry format_message() and exit_code 2.
        if hasattr(exc, "format_message") and getattr(exc, "exit_code", None) == 2:
            fail(_one_line(exc.format_message()))
        raise
    if isinstance(rc, int) and rc:
        sys.exit(rc)
