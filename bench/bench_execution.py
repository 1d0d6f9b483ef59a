"""Execution benchmarks: tick overhead of compiled trees, and a simulated pick-and-place run.

Peer for the tick overhead: py_trees itself, the same number of ``Success`` leaves in a bare
``Sequence`` — the ratio shows what plantorv's per-action pattern (timeout, conditions, effects on the
blackboard, guard, motion leaf, done marker: ~8 behaviours per action) costs over one leaf per action.
"""

from __future__ import annotations

import py_trees

from bench.common import Row, timeit
from plantorv.execution.compiler import compile_plan
from plantorv.execution.context import ExecContext, new_namespace
from plantorv.model.plan import Plan, PlanAction
from plantorv.model.symbolic import Atom, SymbolicState

_A = Atom(predicate="ready", args=("arm1",))


def _plan(n: int) -> Plan:
    # Actions without motion steps complete within one tick, so one tick walks every subtree once.
    actions = tuple(
        PlanAction(index=i, name="noop", parameters=(f"o{i}",), start=float(i), duration=1.0,
                   at_start=(_A,), over_all=(_A,), at_end=(_A,), end_add=(Atom(predicate="done", args=(f"o{i}",)),))
        for i in range(n)
    )
    return Plan(domain="bench", actions=actions, state=SymbolicState(atoms=(_A,)))


def _tick_ours(n: int) -> tuple[float, int]:
    compiled = compile_plan(_plan(n), ExecContext(namespace=new_namespace()))
    tree = py_trees.trees.BehaviourTree(compiled.root)

    def tick() -> None:
        tree.tick()
        assert compiled.root.status == py_trees.common.Status.SUCCESS

    return timeit(tick, repeat=5 if n < 1000 else 3), sum(1 for _ in compiled.root.iterate())


def _tick_peer(n: int) -> float:
    root = py_trees.composites.Sequence(name="peer", memory=True,
                                        children=[py_trees.behaviours.Success(name=f"s{i}") for i in range(n)])
    tree = py_trees.trees.BehaviourTree(root)
    return timeit(tree.tick, repeat=5 if n < 1000 else 3)


def _sim_run() -> tuple[float, int]:
    from plantorv.execution.runner import execute_plan
    from plantorv.execution.sim_robot import SimRobot
    from plantorv.model.plan import MotionStep
    from plantorv.sim.scene import scene_from_world
    from plantorv.sim.scenes import load_world

    ticks = [0]

    def run() -> None:
        world = load_world("sim:demo:colors")
        scene = scene_from_world(world, "sim:demo:colors")
        pairs = [("blue_block", "blue_tray"), ("red_block", "red_tray"), ("blue_block_2", "blue_tray"), ("red_block_2", "red_tray")]
        actions = tuple(
            PlanAction(index=i, name="move", parameters=(o, t), start=5.0 * i, duration=5.0,
                       steps=(MotionStep(kind="pick", object=o), MotionStep(kind="place", object=o, target=t, target_kind="tray")))
            for i, (o, t) in enumerate(pairs)
        )
        report = execute_plan(Plan(domain="bench", actions=actions), scene, SimRobot(world), speed=0.25)
        assert report.success, report.summary()
        ticks[0] = report.ticks

    t = timeit(run, repeat=3)
    return t, ticks[0]


def _place_search() -> tuple[float, float]:
    """(region spot next to a block at the centre of the tower demo's gap, the same region full → error)."""
    from plantorv.errors import ExecutionError
    from plantorv.execution.placement import region_spot
    from plantorv.execution.targets import Belief
    from plantorv.model.symbolic import Region, SymbolicState
    from plantorv.sim.scene import scene_from_world
    from plantorv.sim.scenes import load_world

    world = load_world("sim:demo:tower")
    scene = scene_from_world(world, "sim:demo:tower")

    def belief(radius: float) -> Belief:
        region = Region(symbol="gap", refs=("red_tray", "blue_tray"), center_m=(0.33, 0.0, 0.0), radius_m=radius)
        return Belief.from_scene(scene, {}, SymbolicState(regions=(region,)))

    ok, full = belief(0.1), belief(0.02)

    def fail() -> None:
        try:
            region_spot(full, "orange_block", "gap", 0.004, 0.015, 0.0)
        except ExecutionError:
            return
        raise AssertionError("expected no free spot")

    return timeit(lambda: region_spot(ok, "orange_block", "gap", 0.004, 0.015, 0.0), repeat=3), timeit(fail, repeat=3)


def run(quick: bool) -> list[Row]:
    rows = []
    for n in (10, 100) if quick else (10, 100, 1000):
        ours, nodes = _tick_ours(n)
        peer = _tick_peer(n)
        rows.append(Row("execution", f"tick, {n} actions ({nodes} behaviours)", ours, f"py_trees {n} Success leaves", peer,
                        f"{ours / n * 1e6:.1f} us/action"))
    t, ticks = _sim_run()
    rows.append(Row("execution", f"sim: 4 pick-and-place actions ({ticks} ticks, IK per move)", t, "", None,
                    f"{t / ticks * 1e3:.3f} ms/tick wall"))
    found, none = _place_search()
    rows.append(Row("execution", "place search: free spot beside a block in a 10 cm region", found, "", None, "2F-85 finger clearance"))
    rows.append(Row("execution", "place search: 2 cm region around a block (no spot)", none, "", None, "raises before motion"))
    return rows
