"""``plantorv facts`` (scene → clingo facts + derived relations) and ``plantorv explain`` (instruction → goal, why)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

_SCENE_HELP = "Scene JSON file, or a simulator source such as sim:demo:tower (ground-truth scene)."


def register(app: typer.Typer) -> None:
    app.command("facts", help="Print the clingo facts of a scene and the relations derived from them.")(facts)
    app.command("explain", help="Turn an instruction into goal atoms and explain each one.")(explain)


def _kb(scene: str, const: list[str] | None) -> Any:
    from plantorv.cli.access import knowledge_of
    from plantorv.knowledge.asp import parse_consts
    from plantorv.sim.scene import load_scene_or_sim

    consts = parse_consts(const or [])
    return knowledge_of(load_scene_or_sim(scene), consts=consts)


def facts(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    out: Path = typer.Option(None, "-o", "--out", help="Also write the program (facts + derived atoms) here."),
    const: list[str] = typer.Option(None, "--const", "-c", help="Override a tolerance of relations.lp: NAME=INT."),
    as_json: bool = typer.Option(False, "--json", help="Print symbols, atoms and derived relations as JSON."),
) -> None:
    from plantorv.io.atomic import write_text_atomic

    kb = _kb(scene, const)
    text = kb.text()
    if out is not None:
        write_text_atomic(out, text)
    if as_json:
        typer.echo(json.dumps({
            "frame": kb.frame.name,
            "table_z_mm": kb.table_z_mm,
            "symbols": {sym: sid for sid, sym in kb.table},
            "atoms": [str(a) for a in kb.state.atoms],
            "derived": [str(a) for a in kb.state.derived],
            "regions": [r.model_dump(mode="json") for r in kb.state.regions],
            "consts": kb.consts,
        }, indent=2))
    else:
        typer.echo(text, nl=False)


def explain(
    scene: str = typer.Argument(..., help=_SCENE_HELP),
    instruction: str = typer.Argument(..., help="What to do, in English (quote it)."),
    parser: str = typer.Option("grammar", "--parser", help="grammar (default, deterministic) or llm."),
    endpoint: str = typer.Option(None, "--endpoint", help="llm: base URL (OpenAI-compatible /v1 or Anthropic)."),
    model: str = typer.Option(None, "--model", help="llm: model name."),
    provider: str = typer.Option(None, "--provider", help="llm: openai or anthropic (default: from the endpoint)."),
    api_key_env: str = typer.Option(None, "--api-key-env", help="llm: environment variable holding the API key."),
    repairs: int = typer.Option(None, "--repairs", help="llm: how many times a rejected answer is sent back."),
    const: list[str] = typer.Option(None, "--const", "-c", help="Override a tolerance of relations.lp: NAME=INT."),
    as_json: bool = typer.Option(False, "--json", help="Print the goal as JSON instead of the explanation."),
) -> None:
    from plantorv.knowledge.explain import explain as explain_text
    from plantorv.knowledge.goals import goal_report, parse_instruction

    kb = _kb(scene, const)
    options: dict[str, Any] | None = None
    if parser != "grammar" or endpoint:  # with an endpoint, the grammar hands over what it cannot read
        raw = {"endpoint": endpoint, "model": model, "provider": provider, "api_key_env": api_key_env,
               "max_repairs": repairs}
        options = {k: v for k, v in raw.items() if v is not None}
    goal = parse_instruction(instruction, kb.state, parser=parser, options=options)
    if as_json:
        typer.echo(json.dumps(goal_report(goal, kb.state), indent=2))
    else:
        typer.echo(explain_text(kb, goal), nl=False)
