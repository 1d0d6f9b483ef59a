"""``plantorv pddl`` (scene + instruction → domain.pddl + problem.pddl) and ``plantorv plan`` (→ plan.json)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import typer

from plantorv.sim.source import is_sim_source

_ATOM = re.compile(r"\s*([a-z_]+)\(\s*([a-z0-9_]+(?:\s*,\s*[a-z0-9_]+)*)\s*\)\s*")


def register(app: typer.Typer) -> None:
    app.command("pddl", help="Write the PDDL domain and problem for a scene and an instruction.")(pddl)
    app.command("plan", help="Plan for a scene and an instruction; write a validated plan (JSON).")(plan)


def _goal_atoms(text: str) -> tuple[Any, ...]:
    from plantorv.errors import InputError
    from plantorv.model.symbolic import Atom

    atoms = []
    rest = text.strip()
    while rest:
        m = _ATOM.match(rest)
        if m is None:
            raise InputError(f"cannot read goal atoms at {rest[:30]!r}; write e.g. 'in(red_block,red_tray), on(a,b)'",
                             field="--goal")
        atoms.append(Atom(predicate=m.group(1), args=tuple(a.strip() for a in m.group(2).split(","))))
        rest = rest[m.end():].lstrip(", ")
    if not atoms:
        raise InputError("no goal atoms given", field="--goal")
    return tuple(atoms)


def _load_scene(source: str) -> Any:
    if is_sim_source(source):  # a ground-truth scene from the simulator (imported only then)
        from plantorv.sim.scene import load_scene_or_sim

        return load_scene_or_sim(source)
    from plantorv.io.scenefile import load_scene

    return load_scene(source)


def _state_and_goal(scene_file: str, instruction: str | None, goal: str | None) -> tuple[Any, Any]:
    from plantorv.cli.access import state_with_access
    from plantorv.errors import InputError, KnowledgeError
    from plantorv.knowledge.capacity import make_room
    from plantorv.knowledge.facts import build_state
    from plantorv.model.symbolic import Goal
    from plantorv.perception.footprints import complete_footprints

    scene = complete_footprints(_load_scene(scene_file))  # turns from masks where the scene has none
    state = state_with_access(scene, build_state(scene))
    if goal is not None:
        g = Goal(instruction=instruction or "", atoms=_goal_atoms(goal), parser="atoms")
    elif not instruction:
        raise InputError("give an instruction (e.g. \"put the red block in the red tray\") or --goal ATOMS",
                         field="instruction")
    else:
        try:
            from plantorv.knowledge.goals import parse_instruction
        except ImportError as exc:
            raise KnowledgeError(f"the instruction parser is not available ({exc}); pass --goal ATOMS instead") from exc
        g = parse_instruction(instruction, state)
    state, roomy = make_room(scene, state, g)
    for note in roomy.notes[len(g.notes):]:
        typer.echo(f"note: {note}", err=True)
    return state, roomy


def pddl(
    scene_file: str = typer.Argument(..., help="Scene JSON (from `plantorv perceive`), or sim:demo:NAME."),
    instruction: str = typer.Argument(None, help="What to do, in English."),
    out: Path = typer.Option(..., "-o", "--out", help="Directory for domain.pddl and problem.pddl."),
    goal: str = typer.Option(None, "--goal", help="Goal atoms instead of an instruction: 'in(a,t), on(b,c)'."),
    domain: str = typer.Option("auto", "--domain", help="auto, tray-sorting, stacking or tabletop."),
    arms: int = typer.Option(None, "--arms", help="Number of arms (extra arms mirror the first across the table)."),
) -> None:
    from plantorv.errors import InputError
    from plantorv.planning.solve import prepare, write_pddl

    state, g = _state_and_goal(scene_file, instruction, goal)
    task, dom, problem = prepare(state, g, domain, arms)
    try:
        d, p = write_pddl(problem, dom, out)
    except OSError as exc:
        raise InputError(f"cannot write the PDDL files: {exc.strerror or exc}", source=out) from exc
    typer.echo(f"domain {dom}: {d} {p} ({len(task.items)} objects, {len(task.arms)} arm(s), {len(task.goal)} goal atoms)")


def plan(
    scene_file: str = typer.Argument(None, help="Scene JSON (from `plantorv perceive`), or sim:demo:NAME."),
    instruction: str = typer.Argument(None, help="What to do, in English."),
    out: Path = typer.Option(..., "-o", "--out", help="Plan JSON to write."),
    goal: str = typer.Option(None, "--goal", help="Goal atoms instead of an instruction: 'in(a,t), on(b,c)'."),
    planner: str = typer.Option("auto", "--planner", help="auto (portfolio: LPG first, Tamer joins), lpg, lpg-quality (shorter plans), tamer or aries."),
    timeout: float = typer.Option(60.0, "--timeout", help="Hard wall-clock bound for the engines, seconds."),
    domain: str = typer.Option("auto", "--domain", help="auto, tray-sorting, stacking or tabletop; or your own domain file D.pddl with --problem."),
    problem: Path = typer.Option(None, "--problem", help="Your own PDDL problem file (with --domain D.pddl, no scene): temporal or classical."),
    arms: int = typer.Option(None, "--arms", help="Number of arms (extra arms mirror the first across the table)."),
    pddl_plan: Path = typer.Option(None, "--pddl-plan", help="Also write the plan as PDDL plan text."),
    gantt: Path = typer.Option(None, "--gantt", help="Also write a Gantt chart PNG (one lane per arm)."),
    timeline: bool = typer.Option(False, "--timeline", help="Print a plain-text timeline."),
) -> None:
    from plantorv.errors import InputError, PlanningError
    from plantorv.io.atomic import write_text_atomic
    from plantorv.planning.backends import check_planner, make_planner

    check_planner(planner)  # unknown or missing engine fails before any work
    if timeout <= 0:
        raise PlanningError(f"--timeout must be positive (got {timeout:g})")
    if problem is not None or _domain_file(domain):
        result = _user_plan(scene_file, instruction, goal, domain, problem, arms, planner, timeout)
    else:
        if scene_file is None:
            raise InputError("give a scene (a scene JSON or sim:demo:NAME), or your own PDDL with --domain D.pddl "
                             "--problem P.pddl", field="scene")
        state, g = _state_and_goal(scene_file, instruction, goal)
        result = make_planner(planner, timeout_s=timeout, domain=domain, arms=arms).plan(state, g, scene_file=scene_file)
    target = out
    try:
        write_text_atomic(out, result.model_dump_json(indent=2))
        if pddl_plan is not None or gantt is not None or timeline:
            from plantorv.planning import render  # OpenCV only when a view is asked for
        if pddl_plan is not None:
            target = pddl_plan
            write_text_atomic(pddl_plan, render.pddl_plan_text(result))
        if gantt is not None:
            target = gantt
            render.write_gantt(result, gantt)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", source=target) from exc
    if timeline:
        typer.echo(render.timeline_text(result), nl=False)
    span = f"{len(result.actions)} steps" if result.classical else f"makespan {result.makespan:.2f} s"
    typer.echo(f"plan: {len(result.actions)} actions, {span}, domain {result.domain}, "
               f"engine {result.engine}, validated -> {out}")


def _domain_file(domain: str) -> bool:
    """Is ``--domain`` the user's own domain file rather than one of the shipped domains' names?"""
    return domain.lower().endswith(".pddl") or Path(domain).is_file()


def _user_plan(scene_file: str | None, instruction: str | None, goal: str | None, domain: str, problem: Path | None,
               arms: int | None, planner: str, timeout: float) -> Any:
    """``--domain D.pddl --problem P.pddl``: the user's own PDDL, no scene."""
    from plantorv.errors import InputError
    from plantorv.planning import userpddl

    if problem is None:
        raise InputError(f"--domain {domain} is a domain file: give its problem with --problem P.pddl", field="problem")
    if not _domain_file(domain):
        raise InputError(f"--problem needs the domain file it belongs to (--domain D.pddl), not {domain!r}",
                         field="domain")
    extra = [what for what, v in (("a scene", scene_file), ("an instruction", instruction), ("--goal", goal),
                                  ("--arms", arms)) if v is not None]
    if extra:
        raise InputError(f"{', '.join(extra)} cannot go with --domain/--problem: the problem file has the objects, "
                         "the initial state and the goal", field="problem")
    return userpddl.solve(userpddl.read(domain, problem), planner, timeout)
