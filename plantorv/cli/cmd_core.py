"""``plantorv schema`` and ``plantorv backends``."""

from __future__ import annotations

import json

import typer


def register(app: typer.Typer) -> None:
    app.command("schema", help="Print the JSON Schema of the scene file.")(schema)
    app.command("backends", help="List every registered backend of every kind, and why one cannot load.")(backends)


def schema() -> None:
    from plantorv.io.scenefile import scene_json_schema

    typer.echo(json.dumps(scene_json_schema(), indent=2))


def backends(
    kind: str = typer.Option(None, "--kind", help="Only this kind (segmenter, annotator, depth, planner, robot...)."),
) -> None:
    from rich.console import Console
    from rich.table import Table

    from plantorv import registry

    if kind is not None and kind not in registry.KINDS:
        from plantorv.errors import UnknownBackendError

        raise UnknownBackendError(f"unknown backend kind {kind!r}; kinds: {', '.join(registry.KINDS)}")
    table = Table(title="plantorv backends")
    for col in ("kind", "name", "default", "implementation", "status", "capabilities", "summary"):
        table.add_column(col, overflow="fold")
    for spec in registry.specs(kind):
        reason = registry.availability(spec)
        table.add_row(
            spec.kind,
            spec.name,
            "yes" if spec.default else "",
            f"{spec.module}:{spec.cls}",
            "ok" if reason is None else f"unavailable: {reason}",
            ", ".join(spec.capabilities),
            spec.summary,
        )
    Console(width=160).print(table)
