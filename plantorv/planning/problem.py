"""A :class:`Task` as a unified-planning problem over one of the shipped domains.

The problem is a clone of the parsed domain file (so the written ``domain.pddl`` is the shipped one);
objects, the initial state (including the static reach facts and duration functions) and the goal are
added here. ``clear`` is recomputed from ``on`` rather than trusted, because engines need it exact.
"""

from __future__ import annotations

from fractions import Fraction
from typing import Any

from plantorv.errors import PlanningError
from plantorv.model.symbolic import Atom
from plantorv.planning import durations as dur
from plantorv.planning.domains import parsed_domain
from plantorv.planning.names import ATTR as NAMES_ATTR
from plantorv.planning.names import domain_names, escaped_names
from plantorv.planning.task import Task

# Which initial/goal predicates each domain can state; anything else for a kept object is an error.
# (room is initial-state only: never a goal, see task.GOAL_PREDICATES.)
EXPRESSIBLE = {
    "tray-sorting": {"in", "on_table", "room"},
    "stacking": {"on", "on_table", "clear"},
    "tabletop": {"in", "on", "on_table", "clear", "at_region", "room"},
}
IGNORABLE_INIT = {"tray-sorting": {"at_region", "clear"}, "stacking": {"at_region", "clear", "room"},
                  "tabletop": set()}


def check_expressible(task: Task, domain: str) -> None:
    can = EXPRESSIBLE[domain]
    for a in task.goal:
        if a.predicate not in can:
            raise PlanningError(
                f"domain {domain} cannot express goal {a}; use --domain tabletop or --domain auto"
            )
    for a in task.init:
        if a.predicate not in can and a.predicate not in IGNORABLE_INIT[domain]:
            raise PlanningError(
                f"domain {domain} cannot represent the initial fact {a}; use --domain tabletop or --domain auto"
            )


def build_problem(task: Task, domain: str) -> Any:
    """The ``unified_planning.model.Problem`` for ``task`` in ``domain``."""
    check_expressible(task, domain)
    from unified_planning.model import Object

    p = parsed_domain(domain)
    p.name = f"plantorv-{domain}"
    types = {t.name: t for t in p.user_types}
    fluents = {f.name: f for f in p.fluents}
    objs: dict[str, Any] = {}
    every = [a.symbol for a in task.arms] + list(task.items) + list(task.trays) + list(task.regions)
    names = escaped_names(every, domain_names(p))
    setattr(p, NAMES_ATTR, names)  # read back by convert.plan_actions and kept in the Plan (pddl_names)

    def add(symbols: list[str], type_name: str) -> None:
        for s in symbols:
            if s in objs:
                raise PlanningError(f"symbol {s!r} names two things in the state; symbols must be unique")
            objs[s] = Object(names.get(s, s), types[type_name])
            p.add_object(objs[s])

    add([a.symbol for a in task.arms], "arm")
    add(task.items, "block" if domain == "stacking" else "item")
    if domain != "stacking":
        add(task.trays, "tray")
    if domain == "tabletop":
        add(task.regions, "region")

    def true(name: str, *args: str) -> None:
        p.set_initial_value(fluents[name](*[objs[a] for a in args]), True)

    def number(name: str, value: float, *args: str) -> None:
        # a decimal Fraction prints exactly in PDDL (a float would be written as an approximation)
        p.set_initial_value(fluents[name](*[objs[a] for a in args]), Fraction(str(round(value, 3))))

    can = EXPRESSIBLE[domain]
    for a in task.init:
        if a.predicate in can and a.predicate != "clear":
            true(a.predicate, *a.args)
    covered = {a.args[1] for a in task.init if a.predicate == "on"}
    graspable = {s for s in task.items if task.state.object(s).graspable}
    for s in task.items:
        if "clear" in fluents and s not in covered:
            true("clear", s)
        if s in graspable:
            true("graspable", s)
    if "grip_free" in fluents:  # access: a hemmed item waits for the neighbour that frees it
        hemmed = set(task.hemmed)
        for s in task.items:
            if s not in hemmed:
                true("grip_free", s)
        placed = {g.args[0] for g in task.goal if g.predicate in ("in", "on", "on_table", "at_region")}
        for n, h in task.frees:
            if n in objs and h in objs:
                true("frees", n, h)
        for n, m, h in task.opens:
            if n in objs and m in objs and h in objs:
                true("opens", n, m, h)
        for n in sorted(({n for n, _ in task.frees} | {n for n, _, _ in task.opens}) - placed):
            if n in objs:  # stepping aside ends back where it was: on the table, or in its tray
                tray = next((a.args[1] for a in task.init if a.predicate == "in" and a.args[0] == n), None)
                if tray is None:
                    p.add_goal(fluents["on_table"](objs[n]))
                elif tray in objs:
                    p.add_goal(fluents["in"](objs[n], objs[tray]))
    if not task.opens and any(a.name.endswith("_opening") for a in p.actions):
        # no object needs two neighbours moved: the two-move picks would only widen the engines' search
        kept_actions = [a for a in p.actions if not a.name.endswith("_opening")]
        p.clear_actions()
        p.add_actions(kept_actions)
    if "accepts" in fluents:  # a tray the goal fills takes what the goal sends there and what it holds already
        bound: dict[str, set[str]] = {}
        for g in task.goal:
            if g.predicate == "in":
                bound.setdefault(g.args[1], set()).add(g.args[0])
        for a in task.init:
            if a.predicate == "in" and a.args[1] in bound:
                bound[a.args[1]].add(a.args[0])
        for t in task.trays:
            for s in task.items:
                if t not in bound or s in bound[t]:
                    true("accepts", t, s)
    if "stackable" in fluents:  # onto another item only where the goal puts it (the domains' Stackable)
        for g in task.goal:
            if g.predicate == "on" and g.args[0] in objs and g.args[1] in objs:
                true("stackable", g.args[0], g.args[1])
    for arm in task.arms:
        true("free", arm.symbol)
    _reach_facts(task, domain, true)
    _durations(task, domain, number)
    for g in task.goal:
        p.add_goal(fluents[g.predicate](*[objs[a] for a in g.args]))
    if "holding" in fluents:  # pick/place domains: no arm may end the plan holding an object
        for arm in task.arms:
            p.add_goal(fluents["free"](objs[arm.symbol]))
    return p


def _reach_facts(task: Task, domain: str, true: Any) -> None:
    for arm in task.arms:
        a = arm.symbol
        for s in task.items:
            if task.reaches[(a, s)]:
                true("reaches_item" if domain == "tray-sorting" else "reaches", a, s)
        for t in task.trays if domain != "stacking" else []:
            if task.reaches[(a, t)]:
                true("reaches_tray", a, t)
        for r in task.regions if domain == "tabletop" else []:
            if task.reaches[(a, r)]:
                true("reaches_region", a, r)
    if domain != "stacking":
        for t in task.trays:
            true("tray_free", t)
    if domain == "tabletop":
        for r in task.regions:
            true("region_free", r)
        in_region = {x.args[0] for x in task.init if x.predicate == "at_region"}
        for s in task.items:
            if s not in in_region:
                true("off_region", s)


def _durations(task: Task, domain: str, number: Any) -> None:
    spot = task.spot
    if domain == "tray-sorting":
        for o in task.items:
            for t in task.trays:
                number("table_to_tray", dur.move_duration(spot[o], spot[t]), o, t)
        for f in task.trays:
            for t in task.trays:
                number("tray_to_tray", dur.move_duration(spot[f], spot[t]), f, t)
        return
    for o in task.items:
        number("pick_time", dur.pick_duration(), o)
        number("put_down_time", dur.place_duration(spot[o], spot[o]), o)
        for y in task.items:  # every grounding needs a value, even the never-applicable (o, o)
            number("stack_time", dur.place_duration(spot[o], spot[y]), o, y)
        if domain == "tabletop":
            for t in task.trays:
                number("tray_time", dur.place_duration(spot[o], spot[t]), o, t)
            for r in task.regions:
                number("region_time", dur.place_duration(spot[o], spot[r]), o, r)


def goal_atoms_of(problem: Any) -> tuple[Atom, ...]:
    """The goal atoms of a problem (used for re-read problems)."""
    out = []
    for g in problem.goals:
        for e in g.args if g.is_and() else [g]:
            out.append(Atom(predicate=e.fluent().name, args=tuple(str(x) for x in e.args)))
    return tuple(out)
