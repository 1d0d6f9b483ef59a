"""From a symbolic state and a goal to a small, checked planning task (no unified-planning here).

Only the objects the goal is about, plus every object sharing a stack with them (what stands on a block
that must move has to be moved first; what it stands on is named by ``on``), and the trays and regions
they use are kept, so problems stay small. Before any engine runs, the goal is checked for what can be
told without search: unknown symbols, contradictory goal atoms, objects that cannot be grasped, objects
or places no arm reaches, and full target trays nothing can be taken out of. Each is a one-line
:class:`PlanningError`.

Tray room (``room(T)``, see :mod:`plantorv.model.symbolic`): a tray the knowledge layer measured
(``room_known(T)``) has room only if ``room(T)`` holds; a tray it did not measure (abstract states,
scenes without geometry) is unlimited and gets ``room(T)`` here. The graspable objects in a full target
tray join the task (they may have to make room), and the returned ``Task.state`` carries the added
atoms and the task's arms, so the plan's initial state is the one that was solved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from plantorv.errors import PlanningError
from plantorv.logs import get_logger
from plantorv.model.base import Vec3
from plantorv.model.symbolic import ROOM_KNOWN, Arm, Atom, ObjectSymbol, Region, SymbolicState

log = get_logger("planning")

LOCATION_PREDICATES = ("in", "on", "on_table", "at_region")
GOAL_PREDICATES = ("in", "on", "on_table", "clear", "at_region")


@dataclass
class Task:
    """What a domain-specific problem builder needs; positions are each item's table spot."""

    state: SymbolicState
    goal: tuple[Atom, ...]
    items: list[str]
    trays: list[str]
    regions: list[str]
    arms: list[Arm]
    init: list[Atom]  # the initial atoms restricted to the kept symbols
    spot: dict[str, Vec3 | None] = field(default_factory=dict)  # symbol → position used for reach/duration
    reaches: dict[tuple[str, str], bool] = field(default_factory=dict)  # (arm, symbol) → reachable
    leavers: list[str] = field(default_factory=list)  # objects in a full target tray that need the table to make room
    full_trays: list[str] = field(default_factory=list)  # kept trays that start without room
    hemmed: list[str] = field(default_factory=list)  # kept items whose every grasp a neighbour blocks
    frees: list[tuple[str, str]] = field(default_factory=list)  # (neighbour, hemmed item): moving it frees the item
    opens: list[tuple[str, str, str]] = field(default_factory=list)  # (first, second, hemmed item): moving both frees it

    @property
    def pending(self) -> list[Atom]:
        have = set(self.init)
        return [a for a in self.goal if a not in have]


def _dist(a: Vec3, b: Vec3) -> float:
    return math.dist(a, b)


def arm_reaches(arm: Arm, p: Vec3 | None) -> bool:
    """Unknown positions are assumed reachable (the executor checks the real pose before moving)."""
    if p is None:
        return True
    d = _dist(arm.base_position_m, p)
    return arm.min_reach_m <= d <= arm.reach_m


ZONE_SLACK_M = 0.08  # with several arms, a spot is worked by the arms at most this much further from it than the nearest


def _zoned(reaches: dict[tuple[str, str], bool], arms: list[Arm], spot: dict[str, Vec3 | None],
           goal: tuple[Atom, ...]) -> dict[tuple[str, str], bool]:
    """Several arms: each works the spots on its side of the table (within :data:`ZONE_SLACK_M` of the
    nearest arm that reaches them), not reaching in beside another arm's base, where the bodies would meet
    whatever the timing (execution's interlock then only has to order the arms near the border). A goal
    move that no arm could then make whole (a block on one side for a tray on the other) keeps every arm
    that reaches both ends."""
    if len(arms) < 2:
        return reaches
    out = dict(reaches)
    for s, p in spot.items():
        if p is None:
            continue
        near = [_dist(a.base_position_m, p) for a in arms if reaches[(a.symbol, s)]]
        for a in arms:
            if out[(a.symbol, s)] and near and _dist(a.base_position_m, p) > min(near) + ZONE_SLACK_M:
                out[(a.symbol, s)] = False
    for g in goal:
        ends = [e for e in g.args if e in spot]
        if len(ends) == 2 and not any(all(out[(a.symbol, e)] for e in ends) for a in arms):
            for a in arms:
                if all(reaches[(a.symbol, e)] for e in ends):
                    out.update({(a.symbol, e): True for e in ends})
    return out


def _stack_closure(seed: set[str], on_pairs: list[tuple[str, str]]) -> set[str]:
    out = set(seed)
    changed = True
    while changed:
        changed = False
        for x, y in on_pairs:
            if (x in out) != (y in out):
                out.update((x, y))
                changed = True
    return out


def _check_goal_symbols(state: SymbolicState, goal: tuple[Atom, ...]) -> None:
    objects = {o.symbol: o for o in state.objects}
    regions = {r.symbol for r in state.regions}
    for a in goal:
        if a.predicate not in GOAL_PREDICATES:
            raise PlanningError(
                f"goal atom {a} uses predicate {a.predicate!r}; planning understands {', '.join(GOAL_PREDICATES)}"
            )
        arity = 1 if a.predicate in ("on_table", "clear") else 2
        if len(a.args) != arity:
            raise PlanningError(f"goal atom {a} needs {arity} argument(s)")
        for s in a.args:
            if s not in objects and s not in regions:
                raise PlanningError(f"goal atom {a} names {s!r}, which is not an object or region of the scene")
        first = objects.get(a.args[0])
        if first is None or first.type == "tray":
            raise PlanningError(f"goal atom {a}: {a.args[0]!r} is not an object that can be moved")
        tray = objects.get(a.args[1]) if a.predicate == "in" else None
        if a.predicate == "in" and (tray is None or tray.type != "tray"):
            raise PlanningError(f"goal atom {a}: {a.args[1]!r} is not a tray")
        if a.predicate == "on" and (a.args[1] not in objects or objects[a.args[1]].type == "tray"):
            raise PlanningError(f"goal atom {a}: {a.args[1]!r} is not an object to stack on (use in() for trays)")
        if a.predicate == "at_region" and a.args[1] not in regions:
            raise PlanningError(f"goal atom {a}: {a.args[1]!r} is not a region of the scene")


def _check_contradictions(goal: tuple[Atom, ...]) -> None:
    where: dict[str, Atom] = {}
    below: dict[str, str] = {}
    for a in goal:
        if a.predicate in ("in", "on", "on_table", "at_region"):
            prev = where.get(a.args[0])
            compatible = prev is not None and {prev.predicate, a.predicate} == {"on_table", "at_region"}
            if prev is not None and prev != a and not compatible:
                raise PlanningError(f"goal is contradictory: {prev} and {a} cannot both hold")
            if prev is None or prev.predicate == "on_table":
                where[a.args[0]] = a
        if a.predicate == "on":
            x, y = a.args
            if x == y:
                raise PlanningError(f"goal is contradictory: {a} puts an object on itself")
            for other in goal:
                if other.predicate == "on" and other.args[1] == y and other.args[0] != x:
                    raise PlanningError(f"goal is contradictory: {a} and {other} put two objects on {y}")
                if other.predicate == "clear" and other.args[0] == y:
                    raise PlanningError(f"goal is contradictory: {a} and {other}")
            below[x] = y
    for start in below:  # a cycle in on(x, y) can never hold
        seen = {start}
        cur = start
        while cur in below:
            cur = below[cur]
            if cur in seen:
                raise PlanningError(f"goal is contradictory: the on() atoms form a cycle through {cur}")
            seen.add(cur)


def build_task(state: SymbolicState, goal_atoms: tuple[Atom, ...], arms: list[Arm] | None = None) -> Task:
    """Restrict the state to the goal, compute reach, and reject goals that cannot be reached."""
    goal = tuple(dict.fromkeys(goal_atoms))
    if not goal:
        raise PlanningError("the goal is empty; nothing to plan (check the instruction)")
    _check_goal_symbols(state, goal)
    _check_contradictions(goal)
    objects = {o.symbol: o for o in state.objects}
    regions = {r.symbol: r for r in state.regions}
    arm_list = list(arms if arms is not None else state.arms)
    if not arm_list:
        raise PlanningError("the state has no arm; add one (plantorv plan --arms 1)")

    on_pairs = [(a.args[0], a.args[1]) for a in state.atoms if a.predicate == "on"]
    seed = {s for a in goal for s in a.args if s in objects and objects[s].type != "tray"}
    full = _full_targets(state, goal)
    leavers = _leavers(full, goal, objects)
    items = _stack_closure(seed | set(leavers), on_pairs)
    hemmed, frees, opens = _access(state, items)
    steppers = {n for n, _ in frees} | {n for n, _, _ in opens}
    items = _stack_closure(items | steppers, on_pairs)  # a neighbour that must step aside
    trays = {a.args[1] for a in goal if a.predicate == "in"}
    trays |= {a.args[1] for a in state.atoms if a.predicate == "in" and a.args[0] in items}
    regs = {a.args[1] for a in goal if a.predicate == "at_region"}
    regs |= {a.args[1] for a in state.atoms if a.predicate == "at_region" and a.args[0] in items}
    kept = items | trays | regs
    init = [a for a in state.atoms if all(s in kept for s in a.args)]
    unlimited = _unlimited_trays(state, trays, init)
    init += unlimited
    _check_located(items, init, objects)

    spot = _table_spots(items, trays, regs, init, objects, regions)
    reaches = _zoned({(arm.symbol, s): arm_reaches(arm, spot[s]) for arm in arm_list for s in spot}, arm_list, spot, goal)
    solved_state = state.model_copy(update={"atoms": state.atoms + tuple(unlimited), "arms": tuple(arm_list)})
    task = Task(solved_state, goal, sorted(items), sorted(trays), sorted(regs), arm_list, init, spot, reaches,
                leavers, sorted(set(full) & trays), hemmed, frees, opens)
    _check_reach(task, objects, on_pairs)
    _check_room(task, full, objects)
    return task


def _access(state: SymbolicState, items: set[str]
            ) -> tuple[list[str], list[tuple[str, str]], list[tuple[str, str, str]]]:
    """Items hemmed in by neighbours (knowledge's ``hemmed``), the neighbours that free them, and the
    pairs of neighbours that free them together (``opens``)."""
    hemmed = sorted(a.args[0] for a in state.derived if a.predicate == "hemmed" and a.args[0] in items)
    frees = sorted((a.args[0], a.args[1]) for a in state.derived if a.predicate == "frees" and a.args[1] in hemmed)
    opens = sorted((a.args[0], a.args[1], a.args[2]) for a in state.derived
                   if a.predicate == "opens" and a.args[2] in hemmed)
    return hemmed, frees, opens


def _unlimited_trays(state: SymbolicState, trays: set[str], init: list[Atom]) -> list[Atom]:
    """``room(T)`` for every kept tray whose room was never measured."""
    measured = {a.args[0] for a in state.derived if a.predicate == ROOM_KNOWN}
    have = {a.args[0] for a in init if a.predicate == "room"}
    return [Atom(predicate="room", args=(t,)) for t in sorted(trays - measured - have)]


def _full_targets(state: SymbolicState, goal: tuple[Atom, ...]) -> dict[str, list[str]]:
    """Measured target trays without room (something must enter them) → the objects now in them."""
    measured = {a.args[0] for a in state.derived if a.predicate == ROOM_KNOWN}
    have = set(state.atoms)
    targets = {a.args[1] for a in goal if a.predicate == "in" and a not in have}
    full = {t for t in targets & measured if Atom(predicate="room", args=(t,)) not in have}
    return {t: sorted(a.args[0] for a in state.atoms if a.predicate == "in" and a.args[1] == t) for t in sorted(full)}


def _leavers(full: dict[str, list[str]], goal: tuple[Atom, ...], objects: dict[str, ObjectSymbol]) -> list[str]:
    """Graspable objects in a full target tray with no goal place they can go to straight away.

    They make room by stepping out of the tray for a while, which needs the table (the tray-sorting
    domain has no put-down): an object with no goal, one whose goal keeps it in that very tray
    (``in(o, T)`` already holds), and one bound for another full tray (two full trays swapping). Without
    the last two, the room check let through tasks with no plan (and LPG crashes on those).
    """
    placed_elsewhere = {a.args[0] for a in goal
                        if a.predicate in LOCATION_PREDICATES and not (a.predicate == "in" and a.args[1] in full)}
    return sorted({o for t in full for o in full[t] if objects[o].graspable} - placed_elsewhere)


def _check_room(task: Task, full: dict[str, list[str]], objects: dict[str, ObjectSymbol]) -> None:
    """A full target tray needs something in it that an arm can take out."""
    arms = [a.symbol for a in task.arms]
    for t, inside in full.items():
        movable = [o for o in inside if objects[o].graspable and any(task.reaches[(a, o)] for a in arms)]
        if movable:
            continue
        entering = ", ".join(a.args[0] for a in task.pending if a.predicate == "in" and a.args[1] == t)
        held = (f"it holds {', '.join(inside)}, which no arm can take out (not graspable or out of reach)"
                if inside else "it is empty, but its floor is too small for the object and the gripper's fingers")
        raise PlanningError(f"goal unreachable: tray {t} has no free spot for {entering} ({held}); "
                            "clear the tray or choose another one")


def _check_located(items: set[str], init: list[Atom], objects: dict[str, ObjectSymbol]) -> None:
    located = {a.args[0] for a in init if a.predicate in ("in", "on", "on_table")}
    for s in sorted(items - located):
        raise PlanningError(
            f"object {s} ({objects[s].scene_id}) has no location in the state (no in/on/on_table atom); "
            "re-run perception or fix the scene"
        )


def _table_spots(
    items: set[str],
    trays: set[str],
    regs: set[str],
    init: list[Atom],
    objects: dict[str, ObjectSymbol],
    regions: dict[str, Region],
) -> dict[str, Vec3 | None]:
    """Each item's table spot is the spot of the bottom of its stack (or its tray)."""
    below = {a.args[0]: a.args[1] for a in init if a.predicate == "on"}
    tray_of = {a.args[0]: a.args[1] for a in init if a.predicate == "in"}

    def position(o: ObjectSymbol) -> Vec3 | None:
        if o.position_m is not None and o.frame != "base":
            log.warning("object %s has a camera-frame position; reach is not checked for it", o.symbol)
            return None
        return o.position_m

    spot: dict[str, Vec3 | None] = {}
    for s in items:
        cur, seen = s, {s}
        while cur in below and below[cur] not in seen:
            cur = below[cur]
            seen.add(cur)
        base = tray_of.get(cur)
        spot[s] = position(objects[base]) if base is not None else position(objects[cur])
    for t in trays:
        spot[t] = position(objects[t])
    for r in regs:
        spot[r] = regions[r].center_m
    return spot


def _check_reach(task: Task, objects: dict[str, ObjectSymbol], on_pairs: list[tuple[str, str]]) -> None:
    """Every object that has to move must be graspable, and one arm must reach it and its target."""
    have = set(task.init)
    above: dict[str, str] = {y: x for x, y in on_pairs}
    must_move: dict[str, str | None] = {}  # object → target symbol (None: anywhere)
    for a in task.goal:
        if a in have:
            continue
        if a.predicate == "clear":
            top = above.get(a.args[0])
            if top is not None and top in task.items:
                must_move.setdefault(top, None)
            continue
        must_move[a.args[0]] = a.args[1] if len(a.args) == 2 else None
        if a.predicate == "on":
            top = above.get(a.args[1])
            if top is not None and top != a.args[0]:
                must_move.setdefault(top, None)
    frontier = list(must_move)
    while frontier:  # whatever stands on an object that moves must move first
        top = above.get(frontier.pop())
        if top is not None and top not in must_move:
            must_move[top] = None
            frontier.append(top)
    arms = [a.symbol for a in task.arms]
    freed = {h for _, h in task.frees} | {h for _, _, h in task.opens}
    for obj, target in sorted(must_move.items()):
        o = objects[obj]
        why = f"needed for goal {', '.join(str(a) for a in task.pending if obj in a.args) or 'clearance'}"
        if not o.graspable:
            raise PlanningError(f"goal unreachable: object {obj} ({o.scene_id}) is not graspable ({why})")
        if obj in task.hemmed and obj not in freed:
            raise PlanningError(
                f"goal unreachable: no grasp of {obj} ({o.scene_id}) is clear: the open fingers would touch a "
                f"neighbour or a tray wall at every gripper yaw, and moving no one or two neighbours frees it ({why}); "
                "make room around it by hand"
            )
        if not any(task.reaches[(arm, obj)] for arm in arms):
            raise PlanningError(
                f"goal unreachable: no arm reaches object {obj} ({o.scene_id}) at {_fmt(task.spot[obj])} ({why})"
            )
        if target is not None:
            if not any(task.reaches[(arm, target)] for arm in arms):
                raise PlanningError(
                    f"goal unreachable: no arm reaches {target} at {_fmt(task.spot[target])} ({why})"
                )
            if not any(task.reaches[(arm, obj)] and task.reaches[(arm, target)] for arm in arms):
                raise PlanningError(f"goal unreachable: no single arm reaches both {obj} and {target} ({why})")


def _fmt(p: Vec3 | None) -> str:
    return "an unknown position" if p is None else f"({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m"
