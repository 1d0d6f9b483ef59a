"""PDDL 2.1 ε-separation: dependent happenings at least :data:`EPSILON_S` apart.

LPG puts an arm's next action 0.0001 s after its previous one ends, and two happenings of interfering
actions may fall on one instant. unified-planning's validator (exact fractions) accepts any positive gap,
but PDDL 2.1 validators assume an ε between dependent happenings (VAL's default tolerance, 0.01 s) and
reject mutex happenings at one instant. :func:`separate` reschedules a valid plan so that every pair of
happenings of two interfering actions (one writes what the other reads or writes, arms and locks
included) keeps its order and lies ε apart, durations unchanged: a simple temporal network over the
actions' start times, solved for the earliest starts by Bellman-Ford (longest paths). Actions that do
not interfere are left free, so two arms' branches may start together.
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from typing import Any

from plantorv.logs import get_logger
from plantorv.planning.convert import ground_all
from plantorv.planning.engines import RawAction

log = get_logger("planning")

EPSILON_S = Fraction(1, 100)  # VAL's default tolerance; Tamer's own separation

Touched = list[tuple[frozenset[Any], frozenset[Any]]]
Touch = Callable[[list[RawAction]], Touched]  # actions → (read or written, written) of each
Meet = Callable[[frozenset[Any], frozenset[Any]], bool]  # do two such sets share something?


def _disjoint_meet(a: frozenset[Any], b: frozenset[Any]) -> bool:
    return not a.isdisjoint(b)


def _touch(problem: Any, actions: list[RawAction]) -> list[tuple[frozenset[Any], frozenset[Any]]]:
    """(read or written, written) atoms of each action, internal predicates included."""
    out = []
    for _, name, params, _ in actions:
        g = ground_all(problem.action(name), params)
        writes = frozenset(g["add"]) | frozenset(g["del"])
        out.append((frozenset(g["cond"]) | writes, writes))
    return out


def constraints(problem: Any, actions: list[RawAction], eps: Fraction = EPSILON_S, touch_fn: Touch | None = None,
                meet: Meet = _disjoint_meet) -> list[tuple[int, int, Fraction]]:
    """``(i, j, c)``: start_j ≥ start_i + c, for every ordered happening pair of interfering actions
    (``touch_fn``/``meet``: what each action touches and whether two touch the same; default: the shipped
    domains' boolean atoms)."""
    starts = [Fraction(a[0]) for a in actions]
    durs = [Fraction(a[3]) for a in actions]
    touch = touch_fn(actions) if touch_fn is not None else _touch(problem, actions)
    out: list[tuple[int, int, Fraction]] = []
    for i in range(len(actions)):
        for j in range(i + 1, len(actions)):
            (t_i, w_i), (t_j, w_j) = touch[i], touch[j]
            if not meet(w_i, t_j) and not meet(w_j, t_i):
                continue
            for off_i in (Fraction(0), durs[i]):
                for off_j in (Fraction(0), durs[j]):
                    a, b = starts[i] + off_i, starts[j] + off_j
                    if a < b or (a == b and (starts[i], i) <= (starts[j], j)):  # i's happening first (ties: i)
                        out.append((i, j, off_i - off_j + eps))
                    else:
                        out.append((j, i, off_j - off_i + eps))
    return out


def earliest_starts(n: int, cons: list[tuple[int, int, Fraction]], lower: list[Fraction]) -> list[Fraction] | None:
    """The earliest starts ≥ ``lower`` meeting every constraint; None when they contradict each other."""
    s = list(lower)
    for _ in range(n + 1):
        changed = False
        for i, j, c in cons:
            if s[j] < s[i] + c:
                s[j] = s[i] + c
                changed = True
        if not changed:
            return s
    return None  # a positive cycle: no schedule keeps every order ε apart


def separate(problem: Any, actions: list[RawAction], eps: Fraction = EPSILON_S,
             from_zero: bool = True, touch: Touch | None = None, meet: Meet = _disjoint_meet) -> list[RawAction] | None:
    """``actions`` rescheduled with every dependent pair of happenings ``eps`` apart (None: impossible).
    ``from_zero``: starts as early as the constraints allow; else no action starts before it did."""
    if not actions:
        return []
    # In the plan's own order most constraints settle in one Bellman-Ford pass.
    cons = sorted(constraints(problem, actions, eps, touch, meet), key=lambda c: (Fraction(actions[c[0]][0]), c[0]))
    lower = [Fraction(0)] * len(actions) if from_zero else [Fraction(a[0]) for a in actions]
    s = earliest_starts(len(actions), cons, lower)
    if s is None:
        log.info("no ε-separated schedule keeps this plan's order (durations too close)")
        return None
    return [(decimal_time(s[k]), name, params, dur) for k, (_, name, params, dur) in enumerate(actions)]


def min_separation(problem: Any, actions: list[RawAction]) -> Fraction | None:
    """The smallest gap between two happenings of interfering actions (None: no such pair)."""
    cons = constraints(problem, actions, Fraction(0))
    starts = [Fraction(a[0]) for a in actions]
    gaps = [starts[j] - starts[i] - c for i, j, c in cons]
    return min(gaps) if gaps else None


def decimal_time(x: Fraction) -> str:
    """A start time as the engines write them: exact for the hundredths ε makes."""
    return str(x.numerator) if x.denominator == 1 else f"{float(x):.6f}".rstrip("0").rstrip(".")


def validated_separation(problem: Any, actions: list[RawAction], engine: str, touch: Touch | None = None,
                         meet: Meet = _disjoint_meet) -> list[RawAction] | None:
    """``actions`` (valid) with dependent happenings ε apart, validated again: the earliest such schedule
    first, then one that starts nothing earlier than the engine did; None when neither validates."""
    from plantorv.errors import PlanningError
    from plantorv.planning import convert

    for from_zero in (True, False):
        spaced = separate(problem, actions, from_zero=from_zero, touch=touch, meet=meet)
        if spaced is None:
            continue
        try:
            convert.validate(problem, convert.to_up_plan(problem, spaced), engine)
        except PlanningError as exc:
            log.info("ε-separated schedule rejected: %s", exc)
            continue
        return spaced
    log.warning("the %s plan keeps happenings closer than %s s (PDDL 2.1 validators may reject it)", engine,
                float(EPSILON_S))
    return None
