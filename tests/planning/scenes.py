"""Hand-built symbolic states and goals mirroring the paper's demo tasks (no knowledge layer needed)."""

from __future__ import annotations

from plantorv.model.symbolic import Arm, Atom, Goal, ObjectSymbol, Region, SymbolicState

COLOURS = ("red", "green", "blue", "yellow", "orange", "purple")


def at(pred: str, *args: str) -> Atom:
    return Atom(predicate=pred, args=args)


def tray(symbol: str, x: float, y: float, color: str | None = None) -> ObjectSymbol:
    return ObjectSymbol(symbol=symbol, scene_id=f"id_{symbol}", type="tray", color=color, position_m=(x, y, 0.0))


def block(symbol: str, x: float, y: float, z: float = 0.02, color: str | None = None, graspable: bool = True) -> ObjectSymbol:
    return ObjectSymbol(
        symbol=symbol, scene_id=f"id_{symbol}", type="block", color=color, position_m=(x, y, z),
        size_m=(0.04, 0.04, 0.04), graspable=graspable,
    )


def sort_trays(n: int = 4, arms: tuple[Arm, ...] = (Arm(),)) -> tuple[SymbolicState, Goal]:
    """n blocks on the table, alternately red/blue; goal: each block into the tray of its colour."""
    objs = [tray("red_tray", 0.30, 0.18, "red"), tray("blue_tray", 0.30, -0.18, "blue")]
    atoms = []
    goal = []
    for i in range(n):
        c = "red" if i % 2 == 0 else "blue"
        s = f"{c}_block_{i}"
        objs.append(block(s, 0.22 + 0.015 * (i % 8), -0.08 + 0.03 * (i // 8), color=c))
        atoms += [at("on_table", s), at("clear", s)]
        goal.append(at("in", s, f"{c}_tray"))
    return SymbolicState(objects=tuple(objs), atoms=tuple(atoms), arms=arms), Goal(
        instruction="put each block in the tray of its colour", atoms=tuple(goal)
    )


def tower(n: int = 3, scattered_stacks: int = 3) -> tuple[SymbolicState, Goal]:
    """n blocks dealt onto a few stacks; goal: one tower b1 on b2 ... on bn."""
    objs, atoms = [], []
    stacks: list[list[str]] = [[] for _ in range(scattered_stacks)]
    order = [(i * 5 + 3) % n for i in range(n)]  # a fixed shuffle
    for k, i in enumerate(order):
        stacks[k % scattered_stacks].append(f"b{i + 1}")
    for si, st in enumerate(stacks):
        for h, s in enumerate(st):
            objs.append(block(s, 0.25, -0.12 + 0.12 * si, 0.02 + 0.04 * h))
            atoms.append(at("on_table", s) if h == 0 else at("on", s, st[h - 1]))
        if st:
            atoms.append(at("clear", st[-1]))
    goal = tuple(at("on", f"b{i}", f"b{i + 1}") for i in range(1, n)) + (at("on_table", f"b{n}"),)
    return SymbolicState(objects=tuple(objs), atoms=tuple(atoms)), Goal(instruction="build a tower", atoms=goal)


def colors() -> tuple[SymbolicState, Goal]:
    """Mixed task: red block into the red tray, green block between the trays, blue stacked on yellow."""
    objs = [
        tray("red_tray", 0.30, 0.18, "red"),
        tray("blue_tray", 0.30, -0.18, "blue"),
        block("red_block", 0.20, 0.05, color="red"),
        block("green_block", 0.20, -0.05, color="green"),
        block("blue_block", 0.25, 0.0, color="blue"),
        block("yellow_block", 0.18, 0.12, color="yellow"),
        block("orange_block", 0.25, 0.0, 0.06, color="orange"),  # stands on the blue block: in the way
    ]
    region = Region(symbol="between_red_tray_blue_tray", refs=("red_tray", "blue_tray"), center_m=(0.30, 0.0, 0.0))
    atoms = [
        at("on_table", "red_block"), at("on_table", "green_block"), at("on_table", "blue_block"),
        at("on_table", "yellow_block"), at("on", "orange_block", "blue_block"),
        at("clear", "red_block"), at("clear", "green_block"), at("clear", "yellow_block"), at("clear", "orange_block"),
    ]
    goal = (
        at("in", "red_block", "red_tray"),
        at("at_region", "green_block", "between_red_tray_blue_tray"),
        at("on", "blue_block", "yellow_block"),
    )
    state = SymbolicState(objects=tuple(objs), regions=(region,), atoms=tuple(atoms))
    return state, Goal(instruction="sort by colour", atoms=goal)


def final_state(plan_actions: list, init: set[Atom]) -> set[Atom]:  # type: ignore[type-arg]
    """Apply each action's start/end effects in time order (what execution will see)."""
    events = []
    for a in plan_actions:
        events.append((a.start, 0, a.start_del, a.start_add))
        events.append((a.end, 1, a.end_del, a.end_add))
    state = set(init)
    for _, _, dels, adds in sorted(events, key=lambda e: (e[0], e[1])):
        state -= set(dels)
        state |= set(adds)
    return state
