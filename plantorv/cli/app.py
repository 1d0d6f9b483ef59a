"""Entry point: builds the typer app from the command modules and turns errors into one line + exit 2.

Each module in :data:`COMMAND_MODULES` exposes ``register(app)``; command modules import heavy
libraries inside the command functions only, so ``plantorv --help`` stays fast.
"""

from __future__ import annotations

import importlib
import os
import sys
import traceback
from collections.abc import Sequence

import typer

from plantorv import __version__
from plantorv.errors import PlantorvError
from plantorv.logs import configure

COMMAND_MODULES: tuple[str, ...] = (
    "plantorv.cli.cmd_perceive",
    "plantorv.cli.cmd_core",
    "plantorv.cli.cmd_sim",
    "plantorv.cli.cmd_knowledge",
    "plantorv.cli.cmd_planning",
    "plantorv.cli.cmd_execution",
    "plantorv.cli.cmd_evaluate",
    "plantorv.cli.cmd_solve",
)


INTERRUPTED = 130  # 128 + SIGINT, what a shell reports for Ctrl-C


def _version(value: bool) -> None:
    if value:
        typer.echo(f"plantorv {__version__}")
        raise typer.Exit()


def build_app() -> typer.Typer:
    app = typer.Typer(
        name="plantorv",
        help="One RGB-D photo and one sentence to a robot acting on a tabletop.",
        no_args_is_help=True,
        pretty_exceptions_enable=False,
        add_completion=False,
        rich_markup_mode=None,
    )

    @app.callback()
    def _root(
        verbose: int = typer.Option(0, "--verbose", "-v", count=True, help="More log output (-vv for debug)."),
        version: bool = typer.Option(False, "--version", callback=_version, is_eager=True, help="Print the version."),
    ) -> None:
        configure(verbose)
        if verbose >= 2:
            os.environ["PLANTORV_DEBUG"] = "1"

    for name in COMMAND_MODULES:
        importlib.import_module(name).register(app)
    return app


def _fail(message: str, code: int) -> int:
    sys.stderr.write(f"plantorv: error: {message}\n")
    sys.stderr.flush()
    return code


def _usage_line(exc: Exception) -> str:
    """Click's usage block (usage, a hint, a blank line, the error) as one line that names the help."""
    message = " ".join(str(exc.format_message()).split())  # type: ignore[attr-defined]
    ctx = getattr(exc, "ctx", None)
    command = ctx.command_path if ctx is not None else "plantorv"
    return f"{message} (see `{command} --help`)"


def run(argv: Sequence[str] | None = None) -> int:
    """Run the CLI and return the exit code (for tests and :func:`main`)."""
    # -vv sets PLANTORV_DEBUG for this run only: an in-process caller's next run must not inherit it.
    debug = os.environ.get("PLANTORV_DEBUG")
    try:
        return _run(argv)
    finally:
        if debug is None:
            os.environ.pop("PLANTORV_DEBUG", None)
        else:
            os.environ["PLANTORV_DEBUG"] = debug


def _run(argv: Sequence[str] | None) -> int:
    app = build_app()
    try:
        rv = app(args=list(argv) if argv is not None else None, prog_name="plantorv", standalone_mode=False)
    except PlantorvError as exc:
        if os.environ.get("PLANTORV_DEBUG"):
            traceback.print_exc()
        return _fail(exc.one_line(), exc.exit_code)
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        return _fail("aborted", INTERRUPTED)
    except KeyboardInterrupt:
        return _fail("interrupted", INTERRUPTED)
    except SystemExit as exc:
        return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except Exception as exc:  # noqa: BLE001 - last line of defence: one line, no traceback
        # typer vendors click; recognise its usage errors by class name rather than a private import.
        if any(c.__name__ == "ClickException" for c in type(exc).__mro__):
            return _fail(_usage_line(exc), int(exc.exit_code))  # type: ignore[attr-defined]
        if os.environ.get("PLANTORV_DEBUG"):
            traceback.print_exc()
        return _fail(f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())} (rerun with -vv for details)", 1)
    # typer turns Ctrl-C into a returned 130 (not an exception) when not standalone; commands return None.
    if rv == INTERRUPTED:
        return _fail("interrupted", INTERRUPTED)
    return int(rv) if isinstance(rv, int) else 0


def main() -> None:
    sys.exit(run())
