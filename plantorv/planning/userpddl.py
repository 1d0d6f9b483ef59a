"""Planning for a domain and problem the user brings: PDDL 2.1 temporal or classical, any engine offered.

The files are read by unified-planning's PDDL reader (``either`` types compiled away first,
:mod:`plantorv.planning.either`) and solved by the same engines, in the same forked children under the same
hard wall-clock bound, as the shipped domains (:func:`plantorv.planning.engines.race`). What comes back
is validated against the problem read — unified-planning's time-triggered validator for a temporal plan,
its sequential validator for a classical one — and a temporal plan is re-scheduled with every pair of
dependent happenings ε apart (:mod:`plantorv.planning.separation`, with interference read from every fluent
an action touches: numeric ones, quantified ones by name), then validated again. The result is a
:class:`~plantorv.model.plan.Plan` whose ``domain`` is the user's domain name (execution refuses it) and
whose actions carry the user's action and object names; a classical plan's steps are one time unit each.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

from plantorv.errors import InputError, PlanningError
from plantorv.logs import get_logger
from plantorv.model.plan import Plan, PlanAction
from plantorv.planning import engines
from plantorv.planning.either import compile_either
from plantorv.planning.separation import Touch, validated_separation

log = get_logger("planning")


@dataclass
class UserProblem:
    problem: Any  # the unified-planning problem
    temporal: bool
    domain_file: Path
    problem_file: Path
    domain_name: str
    original: dict[str, str] = field(default_factory=dict)  # compiled action copy → the user's action name

    @property
    def name(self) -> str:
        return str(self.problem.name)


def _said(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if isinstance(exc, KeyError):
        return f"unknown name {text} (not declared in the domain)"
    return text[:200] or type(exc).__name__


def _read(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise InputError(f"no {what} file at this path; give the path of a PDDL {what}", source=path) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the {what} file: {getattr(exc, 'strerror', None) or exc}", source=path) from exc


def read(domain_file: str | Path, problem_file: str | Path) -> UserProblem:
    """Parse the two files; anything unreadable is a one-line :class:`InputError` naming the file."""
    dpath, ppath = Path(domain_file), Path(problem_file)
    dtext, ptext = _read(dpath, "domain"), _read(ppath, "problem")
    try:
        dtext, original = compile_either(dtext)
    except InputError as exc:
        raise InputError(exc.one_line(), source=dpath) from exc
    from unified_planning.io import PDDLReader

    try:
        problem = PDDLReader().parse_problem_string(dtext, ptext)
    except Exception as exc:  # noqa: BLE001 - the reader raises pyparsing, syntax, key and UP errors
        try:  # which of the two files: the domain alone first
            PDDLReader().parse_problem_string(dtext, None)
        except Exception as dexc:  # noqa: BLE001
            raise InputError(f"not a PDDL domain the reader accepts: {_said(dexc)}", source=dpath) from exc
        raise InputError(f"cannot read the problem against this domain: {_said(exc)}", source=ppath) from exc
    temporal = any(hasattr(a, "duration") for a in problem.actions)
    if not problem.goals:
        raise InputError("the problem has no goal", source=ppath)
    from plantorv.planning.pddl_model import parse_sexp

    try:
        name = str(parse_sexp(dtext)[0][1][1])  # type: ignore[index]
    except (IndexError, ValueError):
        name = dpath.stem
    return UserProblem(problem, temporal, dpath, ppath, name, original)


# -- what an action touches, for ε-separation -------------------------------------------------------------

def _fluents(node: Any, binding: dict[str, str], out: set[tuple[str, tuple[str, ...]]]) -> None:
    """Every fluent application under ``node``; an argument that is neither a parameter nor an object (a
    quantified variable, a nested expression) is ``*``."""
    if node.is_fluent_exp():
        args = []
        for a in node.args:
            if a.is_parameter_exp():
                args.append(binding.get(a.parameter().name, "*"))
            elif a.is_object_exp():
                args.append(a.object().name)
            else:
                args.append("*")
                _fluents(a, binding, out)
        out.add((node.fluent().name, tuple(args)))
        return
    for a in node.args:
        _fluents(a, binding, out)


def touches(action: Any, params: tuple[str, ...]) -> tuple[frozenset[Any], frozenset[Any]]:
    """(read or written, written) fluent applications of an action instance."""
    binding = {p.name: v for p, v in zip(action.parameters, params, strict=True)}
    reads: set[tuple[str, tuple[str, ...]]] = set()
    writes: set[tuple[str, tuple[str, ...]]] = set()
    conds = action.conditions.values() if hasattr(action, "duration") else [action.preconditions]
    for cs in conds:
        for c in cs:
            _fluents(c, binding, reads)
    timed = action.effects.values() if hasattr(action, "duration") else [action.effects]
    for effects in timed:
        for e in effects:
            _fluents(e.fluent, binding, writes)
            _fluents(e.value, binding, reads)
            _fluents(e.condition, binding, reads)
    return frozenset(reads | writes), frozenset(writes)


def _meet(a: frozenset[Any], b: frozenset[Any]) -> bool:
    if not a.isdisjoint(b):
        return True
    wild = {n for n, args in a | b if "*" in args}
    return bool(wild) and bool({n for n, _ in a} & {n for n, _ in b} & wild)


def _touch_fn(problem: Any) -> Touch:
    def touch(actions: list[engines.RawAction]) -> list[tuple[frozenset[Any], frozenset[Any]]]:
        return [touches(problem.action(name), params) for _, name, params, _ in actions]
    return touch


# -- solving ---------------------------------------------------------------------------------------------

def _sequential(problem: Any, actions: list[engines.RawAction]) -> Any:
    from unified_planning.plans import ActionInstance, SequentialPlan

    try:
        return SequentialPlan([ActionInstance(problem.action(n), tuple(problem.object(p) for p in ps))
                               for _, n, ps, _ in actions])
    except Exception as exc:  # noqa: BLE001 - an engine named something the problem lacks
        raise PlanningError(f"engine plan names an unknown action or object: {exc}") from exc


def _validate_sequential(problem: Any, plan: Any, engine: str) -> None:
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.engines.plan_validator import SequentialPlanValidator

    with SequentialPlanValidator() as v:
        v.skip_checks = True
        result = v.validate(problem, plan)
    if result.status != ValidationResultStatus.VALID:
        raise PlanningError(f"the plan from {engine} is invalid ({' '.join(str(result.reason or 'invalid').split())[:120]}); not returned")


def solve(user: UserProblem, planner: str = "auto", timeout_s: float = 60.0) -> Plan:
    """Solve, validate and (temporal) ε-separate; every failure is a one-line :class:`PlanningError`."""
    from plantorv.planning import convert
    from plantorv.planning.solve import portfolio

    if timeout_s <= 0:
        raise PlanningError(f"--timeout must be positive (got {timeout_s:g})")
    names = portfolio(planner)
    problem = user.problem
    t0 = time.perf_counter()
    accepted: dict[str, list[engines.RawAction]] = {}
    rejected: list[str] = []

    def accept(outcome: engines.EngineOutcome) -> bool:
        try:
            if user.temporal:
                convert.validate(problem, convert.to_up_plan(problem, outcome.actions), outcome.engine)
                accepted["plan"] = _separated(problem, outcome.actions, outcome.engine)
            else:
                _validate_sequential(problem, _sequential(problem, outcome.actions), outcome.engine)
                accepted["plan"] = outcome.actions
        except PlanningError as exc:
            log.warning("%s", exc)
            rejected.append(str(exc))
            return False
        return True

    delays = {e: (0.0 if i == 0 else 1.0) for i, e in enumerate(names)} if len(names) > 1 else {}
    winner, outcomes = engines.race(problem, names, timeout_s, accept, delays)
    if "plan" not in accepted:
        raise PlanningError(_failure(user, winner, outcomes, rejected, timeout_s))
    return _to_plan(user, accepted["plan"], winner.engine, time.perf_counter() - t0)


def _separated(problem: Any, actions: list[engines.RawAction], engine: str) -> list[engines.RawAction]:
    spaced = validated_separation(problem, actions, engine, touch=_touch_fn(problem), meet=_meet)
    return actions if spaced is None else spaced


def _failure(user: UserProblem, winner: engines.EngineOutcome, outcomes: list[engines.EngineOutcome],
             rejected: list[str], timeout_s: float) -> str:
    what = f"problem {user.name}"
    if winner.status == "unsolvable-proven":
        return f"goal unreachable: {winner.engine} proved that {what} has no plan"
    if rejected:
        return rejected[0]
    if any(o.status == "unsolvable" for o in outcomes):
        return f"goal unreachable: {next(o.engine for o in outcomes if o.status == 'unsolvable')} found no plan for {what}"
    errors = [f"{o.engine} failed: {o.message}" for o in outcomes if o.status == "error"]
    if errors:
        return f"no planning engine solved {what} ({'; '.join(errors)})"
    late = ", ".join(o.engine for o in outcomes if o.status == "timeout")
    return f"planning timed out: {late} found no plan for {what} within {timeout_s:g} s (raise --timeout)"


def _to_plan(user: UserProblem, actions: list[engines.RawAction], engine: str, seconds: float) -> Plan:
    rows = []
    for i, (start, name, params, dur) in enumerate(actions):
        s, d = (Fraction(start), Fraction(dur)) if user.temporal else (Fraction(i), Fraction(1))
        rows.append((s, user.original.get(name, name), params, d))
    rows.sort(key=lambda r: (r[0], r[1]))
    out = tuple(PlanAction(index=i, name=n, parameters=tuple(ps), start=round(float(s), 6), duration=round(float(d), 6))
                for i, (s, n, ps, d) in enumerate(rows))
    return Plan(domain=user.domain_name, engine=engine, validated=True,
                makespan=round(max((a.end for a in out), default=0.0), 6), actions=out, solve_time_s=round(seconds, 4),
                user_pddl=(str(user.domain_file), str(user.problem_file)), classical=not user.temporal)
