"""``plantorv sim ...``: the embedded synthetic world (filled in by the sim work)."""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    sim = typer.Typer(help="Synthetic tabletop scenes: render RGB-D frames, markers and ground truth.", no_args_is_help=True)
    app.add_typer(sim, name="sim")
