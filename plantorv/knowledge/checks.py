"""Goal checks before planning, by clingo (``plantorv/domains/goalcheck.lp``), and goal verification.

:func:`check_goal` reports contradictions (errors), goals already satisfied and objects that must
move but cannot be grasped (information); :func:`verify` tells, after re-perception, which goal
atoms hold. Both grammar and LLM goals go through the same checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from plantorv.knowledge.asp import solve
from plantorv.knowledge.symbols import SYMBOL_RE
from plantorv.model.symbolic import GOAL_PREDICATES, Atom, Goal, SymbolicState

ARITY = {"in": 2, "on": 2, "on_table": 1, "clear": 1, "at_region": 2}
assert set(ARITY) == set(GOAL_PREDICATES)


@dataclass(frozen=True)
class GoalIssue:
    kind: str
    severity: Literal["error", "warning", "info"]
    message: str
    subject: str = ""

    def __str__(self) -> str:
        return f"{self.severity}: {self.message}"


def _fmt(kind: str, x: str, y: tuple[str, ...]) -> str:
    if kind == "two_places":
        return f"{x} cannot be in two places at once ({y[0]} and {y[1]})"
    if kind == "two_on_one":
        return f"{y[0]} and {y[1]} cannot both stand directly on {x}"
    if kind == "stack_cycle":
        return f"the stacking goals form a cycle through {x}"
    if kind == "on_itself":
        return f"{x} cannot be put in or on itself"
    if kind == "covered_but_clear":
        return f"{x} must stay clear but {y[0]} is to be stacked on it"
    if kind == "not_a_tray":
        return f"{y[0]} cannot go in {x}: {x} is not a tray (use 'on' to stack)"
    if kind == "onto_tray":
        return f"{y[0]} on {x}: {x} is a tray, so the goal is in({y[0]},{x})"
    if kind == "moves_fixed":
        return f"{x} is a {y[0]} and is not moved by the robot"
    if kind == "unknown_symbol":
        return f"{x} is not an object of the scene"
    if kind == "unknown_region":
        return f"{x} is not a region of the scene"
    if kind == "ungraspable":
        return f"{x} must move but is not graspable (too wide for the 2F-85, uncertain depth or out of reach)"
    if kind == "inconsistent":
        return f"the scene looks wrong around {x} ({y[0].replace('_', ' ')}); its relations may be misjudged"
    return f"{kind} {x} {' '.join(y)}"


def _args(t: str | int) -> tuple[str, ...]:
    s = str(t)
    if s == "none":
        return ()
    if s.startswith("(") and s.endswith(")"):
        return tuple(p.strip() for p in s[1:-1].split(","))
    return (s,)


def check_atoms_syntax(atoms: tuple[Atom, ...]) -> list[str]:
    """Problems clingo cannot be asked about: unknown predicates, wrong arity, unsafe names."""
    out = []
    for a in atoms:
        if a.predicate not in ARITY:
            out.append(f"unknown predicate {a.predicate!r} (use one of {', '.join(ARITY)})")
        elif len(a.args) != ARITY[a.predicate]:
            out.append(f"{a} needs {ARITY[a.predicate]} argument(s)")
        for x in a.args:
            if not SYMBOL_RE.match(x):
                out.append(f"{x!r} in {a} is not a symbol")
    return out


def check_goal(goal: Goal, state: SymbolicState) -> list[GoalIssue]:
    """Errors (contradictions, wrong types, unknown symbols), then warnings and already-satisfied atoms."""
    issues = [GoalIssue("syntax", "error", m) for m in check_atoms_syntax(goal.atoms)]
    if issues:
        return issues
    lines = [f"goal({a})." for a in goal.atoms]
    lines += [f"init({a})." for a in state.atoms]
    for o in state.objects:
        lines.append(f"object({o.symbol}). type({o.symbol},{o.type}).")
        if o.graspable:
            lines.append(f"graspable({o.symbol}).")
    lines += [f"region({r.symbol})." for r in state.regions]
    lines += [f"{a}." for a in state.derived if a.predicate == "inconsistent"]
    result = solve("\n".join(lines) + "\n", rule_files=("goalcheck.lp",))
    for kind, x, y in result.by_name("error", 3):
        issues.append(GoalIssue(str(kind), "error", _fmt(str(kind), str(x), _args(y)), str(x)))
    for kind, x, y in result.by_name("warning", 3):
        issues.append(GoalIssue(str(kind), "warning", _fmt(str(kind), str(x), _args(y)), str(x)))
    for (g,) in result.by_name("satisfied", 1):
        issues.append(GoalIssue("satisfied", "info", f"{g} already holds", str(g)))
    return issues


def errors(issues: list[GoalIssue]) -> list[GoalIssue]:
    return [i for i in issues if i.severity == "error"]


def verify(goal: Goal, state: SymbolicState) -> dict[Atom, bool]:
    """Each goal atom → whether it holds in ``state`` (e.g. the state re-perceived after execution)."""
    now = set(state.atoms)
    return {a: a in now for a in goal.atoms}
