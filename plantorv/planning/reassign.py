"""Two or more arms really in parallel: an engine's moves re-assigned to arms and list-scheduled.

LPG and Tamer find valid multi-arm plans but schedule them poorly: a move into a tray locks it for the
whole move, and the engines hand moves to arms in an order that leaves each arm waiting for the other's
tray (tray sorting, 8 blocks, two arms: 0.71x the one-arm makespan from LPG, 0.85x from Tamer, where
the trays' loads allow about 0.5x). This post-pass keeps the engine's choice of moves and re-does only
who does them and when, for domains whose every action is a whole move (pick and place in one action,
the arm's first parameter, held from start to end):

- what must stay ordered comes from the engine's plan: two moves that interfere through a fluent other
  than an arm or lock resource (an object's two moves, the room one move frees for another) keep their
  order;
- an arm may take a move when every static precondition holds for it (reach facts);
- list scheduling: of the moves whose predecessors are placed, the one that can start earliest on some
  arm goes there (the arm free, its trays unlocked, its predecessors ended, each ε apart), ties to the
  move the engine started first.

The result replaces the engine's plan only if unified-planning's validator accepts it and its makespan
is shorter; ε-separation then runs on it as on any plan.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from plantorv.errors import PlanningError
from plantorv.logs import get_logger
from plantorv.model.symbolic import Atom
from plantorv.planning import convert
from plantorv.planning.engines import RawAction
from plantorv.planning.partial_order import RESOURCE_PREDICATES
from plantorv.planning.separation import EPSILON_S, decimal_time

log = get_logger("planning")


def _static_atoms(problem: Any) -> tuple[set[str], set[Atom]]:
    statics = {f.name for f in problem.get_static_fluents()}
    init = set()
    for k, v in problem.initial_values.items():
        if k.is_fluent_exp() and k.fluent().name in statics and v.is_bool_constant() and v.bool_constant_value():
            init.add(Atom(predicate=k.fluent().name, args=tuple(str(a) for a in k.args)))
    return statics, init


def _whole_moves(actions: list[RawAction]) -> bool:
    return all([s.kind for s in convert.steps_for(name, params)] == ["pick", "place"] for _, name, params, _ in actions)


def _makespan(actions: list[RawAction]) -> Fraction:
    return max((Fraction(s) + Fraction(d) for s, _, _, d in actions), default=Fraction(0))


def reassign(problem: Any, actions: list[RawAction], eps: Fraction = EPSILON_S) -> list[RawAction]:
    """``actions`` (valid) re-assigned to the problem's arms and list-scheduled, when that validates and is
    shorter."""
    arms = sorted(convert.arm_names(problem))
    if len(arms) < 2 or len(actions) < 2 or not _whole_moves(actions):
        return actions
    order = sorted(range(len(actions)), key=lambda i: (Fraction(actions[i][0]), i))
    acts = [actions[i] for i in order]
    statics, init = _static_atoms(problem)
    full = [convert.ground_all(problem.action(name), params) for _, name, params, _ in acts]
    writes = [{a for a in (*g["add"], *g["del"]) if a.predicate not in RESOURCE_PREDICATES} for g in full]
    touch = [w | {a for a in g["cond"] if a.predicate not in RESOURCE_PREDICATES} for w, g in zip(writes, full, strict=True)]
    preds = [[j for j in range(i) if writes[j] & touch[i] or writes[i] & touch[j]] for i in range(len(acts))]
    allowed: list[list[str]] = []
    for _, name, params, _ in acts:
        ok = []
        for arm in arms:
            g = convert.ground_all(problem.action(name), (arm, *params[1:]))
            if all(a in init for a in g["cond"] if a.predicate in statics):
                ok.append(arm)
        if not ok:
            return actions
        allowed.append(ok)
    locks = [{a.args[0] for a in g["cond"] if a.predicate == "tray_free"} for g in full]
    arm_free = {a: Fraction(0) for a in arms}
    lock_free: dict[str, Fraction] = {}
    end: dict[int, Fraction] = {}
    placed: list[tuple[Fraction, str, tuple[str, ...], str]] = []
    todo = list(range(len(acts)))
    while todo:
        best: tuple[Fraction, int, str] | None = None
        for i in todo:
            if any(p not in end for p in preds[i]):
                continue
            after = max([end[p] + eps for p in preds[i]] + [lock_free.get(t, Fraction(0)) for t in locks[i]] + [Fraction(0)])
            for arm in allowed[i]:
                start = max(after, arm_free[arm])
                if best is None or (start, i) < (best[0], best[1]):
                    best = (start, i, arm)
        if best is None:
            return actions  # a cycle: cannot happen for orderings taken from a valid plan
        start, i, arm = best
        _, name, params, dur = acts[i]
        end[i] = start + Fraction(dur)
        arm_free[arm] = end[i] + eps
        for t in locks[i]:
            lock_free[t] = end[i] + eps
        placed.append((start, name, (arm, *params[1:]), dur))
        todo.remove(i)
    out = [(decimal_time(s), n, p, d) for s, n, p, d in sorted(placed, key=lambda x: x[0])]
    before, after = _makespan(actions), _makespan(out)
    if after >= before:
        return actions
    try:
        convert.validate(problem, convert.to_up_plan(problem, out), "reassign")
    except PlanningError as exc:  # a rejected schedule only means the engine's stays
        log.info("re-assigned schedule rejected: %s", exc)
        return actions
    log.info("moves re-assigned to %d arms: makespan %.2f -> %.2f s", len(arms), float(before), float(after))
    return out

