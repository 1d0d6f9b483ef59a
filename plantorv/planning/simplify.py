"""Drop round trips and detours from an engine's plan.

Satisficing engines (LPG above all) sometimes pick an object and put it straight back into the same
tray, onto the same support or onto the table again, which on a robot is two wasted motions. A round
trip is one arm's pick of X followed by that arm's next action placing X with the same location atoms
X had before the pick (or a single move whose source and target are the same). Each candidate is
removed only if the time-triggered validator still accepts the plan (the later actions are first tried
moved earlier by the freed time, then left where they are), so the result is as valid as the input.
Plans without round trips cost nothing extra.

A detour is an object set down somewhere only to be picked up again later by the same arm (LPG's local
search wanders: a red block put in the pink tray, onto a pink block, into the yellow tray, and only then
into the red tray). Where an arm's pick of X, its place of X and a later pick of X follow each other,
the first two go and the first pick takes the later pick's place in time; the candidate is kept only
if the validator accepts it (the intermediate stop may have been needed: to free a spot, to clear a
block). Each pass removes one detour, earliest first.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from plantorv.errors import PlanningError
from plantorv.model.symbolic import Atom
from plantorv.planning import convert
from plantorv.planning.engines import RawAction

_LOCATION = ("in", "on", "on_table", "at_region")
MAX_PASSES = 50  # each pass removes one round trip


def _where(atoms: tuple[Atom, ...], obj: str) -> frozenset[Atom]:
    return frozenset(a for a in atoms if a.predicate in _LOCATION and a.args and a.args[0] == obj)


def _arm_sequences(problem: Any, actions: list[RawAction]) -> list[list[int]]:
    arms = convert.arm_names(problem)
    by_arm: dict[str, list[int]] = {}
    for i, (_, _, params, _) in enumerate(actions):
        arm = next((p for p in params if p in arms), None)
        if arm is not None:
            by_arm.setdefault(arm, []).append(i)
    return [sorted(seq, key=lambda i: (Fraction(actions[i][0]), i)) for seq in by_arm.values()]


def round_trips(problem: Any, actions: list[RawAction]) -> list[tuple[int, ...]]:
    """Index groups (one or two actions) that leave their object where it was; earliest first."""
    ground = {i: convert.ground(problem.action(a[1]), a[2]) for i, a in enumerate(actions)}
    steps = {i: convert.steps_for(a[1], a[2]) for i, a in enumerate(actions)}
    out: list[tuple[int, ...]] = []
    for seq in _arm_sequences(problem, actions):
        for k, i in enumerate(seq):
            kinds = [s.kind for s in steps[i]]
            if not steps[i]:
                continue
            obj = steps[i][0].object
            before = _where(ground[i]["at_start"], obj)
            if kinds == ["pick", "place"] and before and _where(ground[i]["end_add"], obj) == before:
                out.append((i,))
            elif kinds == ["pick"] and k + 1 < len(seq):
                j = seq[k + 1]
                if [s.kind for s in steps[j]] == ["place"] and steps[j][0].object == obj and before \
                        and _where(ground[j]["end_add"], obj) == before:
                    out.append((i, j))
    return sorted(out, key=lambda g: (Fraction(actions[g[0]][0]), g))


def detours(problem: Any, actions: list[RawAction]) -> list[tuple[int, int, int]]:
    """(first pick, its place, the later pick) of one object by one arm, with nothing of that object
    between them; earliest first. Only separate pick and place actions (a combined move has none)."""
    steps = {i: convert.steps_for(a[1], a[2]) for i, a in enumerate(actions)}
    out: list[tuple[int, int, int]] = []
    for seq in _arm_sequences(problem, actions):
        last: dict[str, tuple[int, int]] = {}  # object → (its pick, the place after it)
        for k, i in enumerate(seq):
            kinds = [st.kind for st in steps[i]]
            if kinds != ["pick"] or k + 1 >= len(seq):
                continue
            obj = steps[i][0].object
            j = seq[k + 1]
            if obj in last:
                out.append((*last[obj], i))
            if [st.kind for st in steps[j]] == ["place"] and steps[j][0].object == obj:
                last[obj] = (i, j)
            else:
                last.pop(obj, None)
    return sorted(out, key=lambda g: (Fraction(actions[g[0]][0]), g))


def _skip_detour(actions: list[RawAction], group: tuple[int, int, int]) -> list[RawAction]:
    first, _, later = group
    moved = (actions[later][0], actions[first][1], actions[first][2], actions[first][3])
    return [moved if i == later else a for i, a in enumerate(actions) if i not in group[:2]]


def drop_detours(problem: Any, actions: list[RawAction]) -> list[RawAction]:
    """``actions`` (already valid) without the detours the validator lets go."""
    current = list(actions)
    for _ in range(MAX_PASSES):
        for group in detours(problem, current):
            trial = _skip_detour(current, group)
            if _valid(problem, trial):
                current = trial
                break
        else:
            return current
    return current


def _valid(problem: Any, actions: list[RawAction]) -> bool:
    try:
        convert.validate(problem, convert.to_up_plan(problem, actions), "simplify")
    except PlanningError:
        return False
    return True


def _without(actions: list[RawAction], group: tuple[int, ...], shift: bool) -> list[RawAction]:
    start = min(Fraction(actions[i][0]) for i in group)
    end = max(Fraction(actions[i][0]) + Fraction(actions[i][3]) for i in group)
    out = []
    for i, (s, name, params, d) in enumerate(actions):
        if i in group:
            continue
        t = Fraction(s)
        if shift and t >= end:
            t -= end - start
        out.append((str(t), name, params, d))
    return out


def drop_round_trips(problem: Any, actions: list[RawAction]) -> list[RawAction]:
    """``actions`` (already valid) without the round trips the validator lets go."""
    current = list(actions)
    for _ in range(MAX_PASSES):
        for group in round_trips(problem, current):
            trial = next((t for t in (_without(current, group, True), _without(current, group, False))
                          if _valid(problem, t)), None)
            if trial is not None:
                current = trial
                break
        else:
            return current
    return current
