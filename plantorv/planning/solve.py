"""The planning entry points: state + goal → validated :class:`Plan`, and state + goal → PDDL files."""

from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Any

from plantorv.errors import PlanningError
from plantorv.io.atomic import write_text_atomic
from plantorv.logs import get_logger
from plantorv.model.plan import Plan
from plantorv.model.symbolic import Arm, Goal, SymbolicState
from plantorv.planning import convert, engines
from plantorv.planning.domains import DOMAINS, choose_domain, domain_text
from plantorv.planning.names import names_of
from plantorv.planning.partial_order import derive_orderings
from plantorv.planning.problem import build_problem
from plantorv.planning.reassign import reassign
from plantorv.planning.separation import validated_separation
from plantorv.planning.simplify import drop_detours, drop_round_trips
from plantorv.planning.task import Task, build_task

log = get_logger("planning")

PLANNERS = ("auto", "lpg", "lpg-quality", "tamer", "aries")
DEFAULT_TIMEOUT_S = 60.0
# auto: on tiny single-arm problems Tamer (~0.05 s) beats LPG's fixed ~0.15 s, so both race at once;
# otherwise LPG runs alone on both cores and Tamer joins only if LPG has not answered after this long.
TINY_PENDING_ATOMS = 6
TAMER_DELAY_S = 1.0


def arms_for(state: SymbolicState, n: int | None) -> list[Arm]:
    """The first ``n`` arms of the state; missing ones mirror an existing arm across the workspace.

    A mirrored arm stands on the far side of the objects' centroid with the same reach, which is how a
    second arm is usually mounted facing the first across a table.
    """
    have = list(state.arms)
    if n is None:
        return have
    if n < 1:
        raise PlanningError(f"--arms must be at least 1 (got {n})")
    if n <= len(have):
        return have[:n]
    if not have:
        have = [Arm()]
    pts = [o.position_m for o in state.objects if o.position_m is not None and o.frame == "base"]
    cx = sum(p[0] for p in pts) / len(pts) if pts else 0.3
    cy = sum(p[1] for p in pts) / len(pts) if pts else 0.0
    out = list(have)
    k = 0
    while len(out) < n:
        src = have[k % len(have)]
        bx, by, bz = src.base_position_m
        out.append(
            Arm(symbol=f"arm{len(out) + 1}", base_position_m=(2 * cx - bx, 2 * cy - by, bz), reach_m=src.reach_m,
                min_reach_m=src.min_reach_m)
        )
        k += 1
    return out


def prepare(state: SymbolicState, goal: Goal, domain: str = "auto", arms: int | None = None) -> tuple[Task, str, Any]:
    """The checked task, the chosen domain and the unified-planning problem."""
    task = build_task(state, goal.atoms, arms_for(state, arms))
    if domain == "auto":
        # objects kept only to make room in a full tray may have to go back on the table: tabletop can say so
        # ... and a neighbour moved aside to free a hemmed item goes down on the table
        dom = "tabletop" if task.leavers or task.frees or task.opens else choose_domain(state, task.goal, set(task.items))
    elif domain in DOMAINS:
        dom = domain
    else:
        raise PlanningError(f"unknown domain {domain!r}; choose auto or one of: {', '.join(DOMAINS)}")
    return task, dom, build_problem(task, dom)


def write_pddl(problem: Any, domain: str, out_dir: str | Path) -> tuple[Path, Path]:
    """``domain.pddl`` (the shipped file, verbatim) and ``problem.pddl`` (written by unified-planning)."""
    from unified_planning.io import PDDLWriter

    out = Path(out_dir)
    # unified-planning names the domain "<problem name>-domain"; point the problem at the shipped one,
    # or planners that check the name (LPG: "this problem needs another domain file") refuse the pair
    problem_text, n = re.subn(r"\(:domain [^)\s]+\)", f"(:domain {domain})", PDDLWriter(problem).get_problem(), count=1)
    if n != 1:
        raise PlanningError("unified-planning wrote a problem without a (:domain ...) line; cannot link it")
    d = write_text_atomic(out / "domain.pddl", domain_text(domain))
    p = write_text_atomic(out / "problem.pddl", problem_text)
    return d, p


def portfolio(planner: str) -> list[str]:
    if planner not in PLANNERS:
        raise PlanningError(f"unknown planner {planner!r}; choose one of: {', '.join(PLANNERS)}")
    if planner != "auto":
        engines.require(planner)
        return [planner]
    chosen = [e for e in engines.PORTFOLIO[:2] if engines.installed(e)]  # 2 cores: race at most two
    if not chosen:
        raise PlanningError(f"no planning engine is installed; install one with `{engines.install_hint('lpg')}`")
    return chosen


def schedule(names: list[str], task: Task) -> dict[str, float]:
    """Start delays for the ``auto`` portfolio (see :data:`TAMER_DELAY_S`)."""
    if len(names) < 2:
        return {}
    tiny = len(task.pending) <= TINY_PENDING_ATOMS and len(task.arms) == 1
    return {} if tiny else {e: (0.0 if i == 0 else TAMER_DELAY_S) for i, e in enumerate(names)}


def plan_goal(
    state: SymbolicState,
    goal: Goal,
    *,
    planner: str = "auto",
    timeout_s: float = DEFAULT_TIMEOUT_S,
    domain: str = "auto",
    arms: int | None = None,
    scene_file: str | None = None,
) -> Plan:
    """Solve, validate, deorder. Every failure is a one-line :class:`PlanningError`."""
    if timeout_s <= 0:
        raise PlanningError(f"--timeout must be positive (got {timeout_s})")
    names = portfolio(planner)
    t0 = time.perf_counter()
    task, dom, problem = prepare(state, goal, domain, arms)
    if not task.pending:
        return _to_plan(task, dom, goal, problem, None, "none", scene_file, time.perf_counter() - t0)

    accepted: dict[str, Any] = {}
    rejected: list[str] = []

    def accept(outcome: engines.EngineOutcome) -> bool:
        try:
            up_plan = convert.to_up_plan(problem, outcome.actions)
            convert.validate(problem, up_plan, outcome.engine)
        except PlanningError as exc:
            log.warning("%s", exc)
            rejected.append(str(exc))
            return False
        kept = drop_round_trips(problem, drop_detours(problem, drop_round_trips(problem, outcome.actions)))
        kept = reassign(problem, kept)  # several arms: who does each move, and when
        if kept != outcome.actions:
            log.info("%s plan simplified and re-scheduled: %d -> %d actions", outcome.engine, len(outcome.actions), len(kept))
            up_plan = convert.to_up_plan(problem, kept)
        accepted["plan"] = _separated(problem, kept, up_plan, outcome.engine)
        return True

    winner, outcomes = engines.race(problem, names, timeout_s, accept, schedule(names, task))
    if "plan" not in accepted:
        msg = _failure(winner, outcomes, rejected, goal, timeout_s)
        if task.full_trays and msg.startswith("goal unreachable"):
            msg += f" (tray(s) {', '.join(task.full_trays)} start with no free spot)"
        raise PlanningError(msg)
    log.info("plan from %s in %.3f s", winner.engine, winner.seconds)
    return _to_plan(task, dom, goal, problem, accepted["plan"], winner.engine, scene_file, time.perf_counter() - t0)


def _separated(problem: Any, actions: list[engines.RawAction], up_plan: Any, engine: str) -> Any:
    """The plan with dependent happenings ε apart (:mod:`separation`); else the engine's plan."""
    spaced = validated_separation(problem, actions, engine)
    return up_plan if spaced is None else convert.to_up_plan(problem, spaced)


def _failure(
    winner: engines.EngineOutcome, outcomes: list[engines.EngineOutcome], rejected: list[str], goal: Goal,
    timeout_s: float,
) -> str:
    """One line for a race without an accepted plan. An engine that answered (a rejected plan, "no plan
    found") outranks one that crashed or errored: an error says nothing about the goal, so it is named
    only when no engine answered, together with what every engine said."""
    goal_text = ", ".join(str(a) for a in goal.atoms)
    if winner.status == "unsolvable-proven":
        return f"goal unreachable: {winner.engine} proved that no plan reaches {goal_text}"
    if rejected:
        return rejected[0]
    timed = [o.engine for o in outcomes if o.status == "timeout"]
    unsolvable = [o for o in outcomes if o.status == "unsolvable"]
    if unsolvable:
        extra = f"; {', '.join(timed)} timed out after {timeout_s:g} s" if timed else ""
        return (f"goal unreachable: {unsolvable[0].engine} found no plan for {goal_text} "
                f"(its search ended without one){extra}")
    if any(o.status == "error" for o in outcomes):
        said = [f"{o.engine} failed: {o.message}" if o.status == "error" else f"{o.engine} timed out after "
                f"{timeout_s:g} s" for o in outcomes if o.status in ("error", "timeout")]
        return f"no planning engine found a plan ({'; '.join(said)})"
    late = ", ".join(timed)
    return f"planning timed out: {late} found no plan within {timeout_s:g} s (raise --timeout or simplify the goal)"


def _to_plan(
    task: Task, dom: str, goal: Goal, problem: Any, up_plan: Any, engine: str, scene_file: str | None,
    seconds: float,
) -> Plan:
    actions = convert.plan_actions(problem, up_plan) if up_plan is not None else []
    full = [convert.ground_all(problem.action(a.name), a.parameters) for a in actions]
    orderings = derive_orderings(actions, full)
    makespan = max((a.end for a in actions), default=0.0)
    symbols = {o.symbol: o.scene_id for o in task.state.objects if o.symbol in set(task.items + task.trays)}
    return Plan(
        domain=dom,
        instruction=goal.instruction,
        goal=task.goal,
        engine=engine,
        validated=True,
        makespan=round(makespan, 6),
        actions=tuple(actions),
        orderings=tuple(orderings),
        state=task.state,
        symbols=symbols,
        pddl_names=names_of(problem),
        scene_file=scene_file,
        solve_time_s=round(seconds, 4),
    )
