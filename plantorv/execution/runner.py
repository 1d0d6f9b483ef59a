"""Run a compiled plan on a robot: tick until done, stop the arm on any failure, report per action.

:func:`execute_plan` is the library entry point (the ``execute`` and ``solve`` commands call it);
:func:`dry_run` computes every primitive's waypoints without a robot, for preview.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import py_trees
from py_trees.common import Status

from plantorv.errors import ExecutionError
from plantorv.execution import primitives
from plantorv.execution.compiler import CompiledTree, compile_plan, default_arm, execution_order
from plantorv.execution.context import ActionRecord, ExecContext, new_namespace
from plantorv.execution.interlock import Interlock
from plantorv.execution.motion import MotionConfig
from plantorv.execution.primitives import Primitive
from plantorv.execution.recovery import set_down_all
from plantorv.execution.robot import Robot
from plantorv.execution.safety import SafetyLimits
from plantorv.execution.targets import Belief
from plantorv.logs import get_logger
from plantorv.model.plan import Plan, PlanAction
from plantorv.model.scene import Scene
from plantorv.model.symbolic import Atom

log = get_logger("execution")

TICK_PERIOD_S = 0.02
MAX_TICKS = 200_000


@dataclass
class ExecutionReport:
    success: bool
    ticks: int
    duration_s: float  # on the robot's clock
    actions: list[ActionRecord]
    commands: list[str] = field(default_factory=list)
    failed_action: ActionRecord | None = None
    final_atoms: frozenset[Atom] = frozenset()  # the symbolic world state when the tree stopped
    goal: tuple[Atom, ...] = ()
    # symbol → (x, y, bottom, top, yaw) in the base frame where the robot left each object it knows
    final_boxes: dict[str, tuple[float, float, float, float, float]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)  # what was done after the tree stopped (objects set down)
    simulated: bool = False  # duration_s is simulated time (sim, mock), not wall time

    @property
    def goal_reached(self) -> bool:
        """Every goal atom of the plan holds in the final symbolic state."""
        return all(a in self.final_atoms for a in self.goal)

    @property
    def reason(self) -> str | None:
        return self.failed_action.reason if self.failed_action else None

    def summary(self) -> str:
        lines = [f"{'succeeded' if self.success else 'FAILED'}: {len(self.actions)} actions, {self.ticks} ticks, {self.duration_s:.1f} s{' simulated' if self.simulated else ''}, {len(self.commands)} robot commands"]
        for r in self.actions:
            why = f"  ({r.reason})" if r.reason else ""
            lines.append(f"  a{r.index:<3} {r.status:<8} {r.label} @{r.arm}{why}")
        lines += [f"  {n}" for n in self.notes]
        return "\n".join(lines)


def _robots(plan: Plan, robot: Robot | Mapping[str, Robot]) -> dict[str, Robot]:
    from plantorv.execution.arms import plan_arms

    arms = plan_arms(plan)
    robots = {arms[0] if arms else default_arm(plan): robot} if isinstance(robot, Robot) else dict(robot)
    missing = [a for a in arms if a not in robots]
    if missing:
        raise ExecutionError(
            f"the plan uses arm(s) {', '.join(arms)} but no robot is given for {', '.join(missing)}; "
            "pass one robot per arm (or re-plan with --arms 1)"
        )
    return robots


def tray_arrivals(plan: Plan) -> dict[str, int]:
    """Tray symbol → number of objects the plan places into it."""
    out: dict[str, int] = {}
    for a in plan.actions:
        for st in a.steps:
            if st.kind == "place" and st.target_kind == "tray" and st.target:
                out[st.target] = out.get(st.target, 0) + 1
    return out


def stack_arrivals(plan: Plan) -> dict[str, tuple[str, ...]]:
    """Symbol → the objects the plan stacks on it."""
    out: dict[str, tuple[str, ...]] = {}
    for a in plan.actions:
        for st in a.steps:
            if st.kind == "place" and st.target_kind == "block" and st.target:
                out[st.target] = (*out.get(st.target, ()), st.object)
    return out


def execute_plan(
    plan: Plan,
    scene: Scene | None,
    robot: Robot | Mapping[str, Robot],
    *,
    speed: float = 0.1,
    accel: float = 0.5,
    motion: MotionConfig | None = None,
    on_tick: Callable[[CompiledTree, int], None] | None = None,
    period_s: float = TICK_PERIOD_S,
    max_ticks: int = MAX_TICKS,
) -> ExecutionReport:
    """Execute ``plan`` on connected robot(s); never raises for a failed action (see the report)."""
    robots = _robots(plan, robot)
    for r in robots.values():
        r.setup()
    belief = Belief.from_scene(scene, plan.symbols, plan.state) if scene is not None else None
    if belief is not None:
        belief.tray_arrivals, belief.stack_arrivals = tray_arrivals(plan), stack_arrivals(plan)
    clock_robot = next(iter(robots.values()))
    cfg = motion or MotionConfig()
    ctx = ExecContext(
        namespace=new_namespace(), robots=robots, belief=belief, motion=cfg,
        speed_m_s=speed, accel_m_s2=accel, clock=clock_robot.clock,
        interlock=Interlock(robots, cfg.tcp_offset_m) if len(robots) > 1 else None,
    )
    compiled = compile_plan(plan, ctx)
    tree = py_trees.trees.BehaviourTree(compiled.root)
    t0 = clock_robot.clock()
    ticks = 0
    try:
        while ticks < max_ticks:
            tree.tick()
            ticks += 1
            if on_tick is not None:
                on_tick(compiled, ticks)
            if compiled.root.status != Status.RUNNING:
                break
            # Simulated robots move their own clocks; real ones move on their own, so wait once for all.
            sims = [r for r in robots.values() if r.simulated]
            for r in sims:
                r.advance(period_s)
            if len(sims) < len(robots):
                time.sleep(period_s)
        else:
            raise ExecutionError(f"execution did not finish within {max_ticks} ticks")
    finally:
        if compiled.root.status == Status.RUNNING:
            compiled.root.stop(Status.INVALID)  # halts leaves, which stop the arms
        if compiled.root.status != Status.SUCCESS:
            for r in robots.values():
                r.stop()
    # What a stopped tree left in a gripper goes down on the table, where the next photo sees it.
    notes = [] if compiled.root.status == Status.SUCCESS else set_down_all(
        ctx.held, robots, belief, ctx.motion, speed, accel, period_s)
    records = [ctx.records[a.index] for a in plan.actions]
    failures = sorted((r for r in records if r.status == "failure"), key=lambda r: r.failure_order)
    failed = failures[0] if failures else None
    for rec in records:
        if rec.status == "running":  # preempted when another branch failed
            rec.status, rec.reason = "halted", f"halted: a{failed.index} failed" if failed else "halted"
    if failed is None and compiled.root.status != Status.SUCCESS:
        failed = next((r for r in records if r.status != "success"), None)
        if failed is not None:
            failed.fail("halted before it finished")
    commands = [c for r in robots.values() for c in r.commands]
    final = frozenset(_release_blackboard(ctx.namespace))
    return ExecutionReport(compiled.root.status == Status.SUCCESS, ticks, clock_robot.clock() - t0, records, commands, failed,
                           final, plan.goal, _boxes(belief), notes, simulated=bool(getattr(clock_robot, "simulated", False)))


def _boxes(belief: Belief | None) -> dict[str, tuple[float, float, float, float, float]]:
    if belief is None:
        return {}
    out = {}
    for sym, sid in belief.symbols.items():
        p = belief.poses.get(sid)
        if p is not None and p.kind != "tray":
            out[sym] = (p.xy[0], p.xy[1], p.bottom_z, p.top_m[2], p.yaw_rad)
    return out


def _release_blackboard(namespace: str) -> set[Atom]:
    """The final atoms; the tree's keys are removed (the py_trees blackboard lives as long as the process)."""
    atoms: set[Atom] = set(py_trees.blackboard.Blackboard.get(f"{namespace}/atoms") or ())
    for key in ("atoms", "done"):
        py_trees.blackboard.Blackboard.unset(f"{namespace}/{key}")
    return atoms


def dry_run(plan: Plan, scene: Scene, *, motion: MotionConfig | None = None, start: primitives.TcpPose | None = None) -> list[tuple[PlanAction, list[Primitive]]]:
    """Every action's primitives with their target poses, in execution order, without a robot."""
    cfg = motion or MotionConfig()
    belief = Belief.from_scene(scene, plan.symbols, plan.state)
    belief.tray_arrivals, belief.stack_arrivals = tray_arrivals(plan), stack_arrivals(plan)
    pose = start or primitives.home_pose(cfg)
    out: list[tuple[PlanAction, list[Primitive]]] = []
    for action in execution_order(plan):
        prims = primitives.preview(belief, action.steps, pose, cfg)
        if prims:
            pose = prims[-1].end_pose
        out.append((action, prims))
    return out


def check_reachable(prims: list[Primitive], limits: SafetyLimits | None = None, motion: MotionConfig | None = None) -> list[str]:
    """Why any waypoint would be refused: the safety limits, then the UR3's inverse kinematics."""
    import numpy as np

    from plantorv.execution import kinematics

    limits = limits or SafetyLimits()
    tool = primitives.tool_transform(motion or MotionConfig())
    q = np.array(kinematics.UR3_HOME_Q)
    problems = []
    prev: primitives.TcpPose | None = None
    for prim in prims:
        for wp in prim.waypoints:
            if wp.pose is None:
                continue
            why = limits.violation(wp.pose) or (limits.path_violation(prev, wp.pose) if prev is not None else None)
            prev = wp.pose
            if why is None:
                sol = kinematics.inverse(wp.pose.transform().matrix(), q, tool)
                if sol is None:
                    why = "the UR3 has no inverse-kinematics solution there"
                else:
                    q = sol
            if why is not None:
                problems.append(f"{prim.kind} {prim.object} {wp.name} {wp.pose}: {why}")
    return problems
