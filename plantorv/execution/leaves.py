"""The behaviours a compiled plan is made of (PlanSys2's action pattern, on py_trees 2.x).

Condition and effect leaves read and write the symbolic world state on the blackboard; the motion
leaf drives a robot without ever blocking: it sends one command, returns RUNNING, and polls on the
next tick. Halting a running motion (timeout, guard, a failed sibling branch) stops the robot.
"""

from __future__ import annotations

import numpy as np
import py_trees
from py_trees.common import Access, Status

from plantorv.errors import PlantorvError
from plantorv.execution import primitives
from plantorv.execution.context import ActionRecord, ExecContext
from plantorv.execution.interlock import Interlock
from plantorv.execution.motion import for_arm
from plantorv.execution.poses import Waypoint
from plantorv.execution.primitives import Primitive
from plantorv.execution.robot import Robot
from plantorv.logs import get_logger
from plantorv.model.plan import MotionStep, PlanAction
from plantorv.model.symbolic import Atom

log = get_logger("execution")

TUCKED_M = 0.02  # an arm this close to its tucked spot has no way left to make


def atoms_text(atoms: tuple[Atom, ...] | list[Atom]) -> str:
    return ", ".join(str(a) for a in atoms) or "-"


class _StateLeaf(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, ctx: ExecContext, record: ActionRecord | None, write: bool = False) -> None:
        super().__init__(name=name)
        self.ctx = ctx
        self.record = record
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        self.bb.register_key(key="atoms", access=Access.WRITE if write else Access.READ)
        self.bb.register_key(key="done", access=Access.WRITE if write else Access.READ)


class CheckAtoms(_StateLeaf):
    """SUCCESS when every atom holds in the world state; FAILURE naming the first that does not."""

    def __init__(self, name: str, ctx: ExecContext, atoms: tuple[Atom, ...], phase: str, record: ActionRecord | None) -> None:
        super().__init__(name, ctx, record)
        self.atoms = atoms
        self.phase = phase

    def update(self) -> Status:
        world: set[Atom] = self.bb.atoms
        missing = [a for a in self.atoms if a not in world]
        if missing:
            self.feedback_message = f"{self.phase} condition {missing[0]} does not hold"
            if self.record is not None:
                self.record.fail(f"{self.phase} condition {atoms_text(missing)} does not hold")
            return Status.FAILURE
        self.feedback_message = ""
        return Status.SUCCESS


class ApplyEffects(_StateLeaf):
    """Delete then add atoms (PDDL semantics: adds win over deletes of the same atom)."""

    def __init__(self, name: str, ctx: ExecContext, add: tuple[Atom, ...], delete: tuple[Atom, ...], record: ActionRecord | None) -> None:
        super().__init__(name, ctx, record, write=True)
        self.add, self.delete = add, delete

    def update(self) -> Status:
        # In place: copying the set per action would make a long plan quadratic.
        world: set[Atom] = self.bb.atoms
        world.difference_update(self.delete)
        world.update(self.add)
        self.bb.atoms = world  # written back so the blackboard's activity stream sees the change
        return Status.SUCCESS


class MarkDone(_StateLeaf):
    """Records the action as finished so waits in other branches may proceed."""

    def __init__(self, name: str, ctx: ExecContext, record: ActionRecord) -> None:
        super().__init__(name, ctx, record, write=True)

    def update(self) -> Status:
        assert self.record is not None
        done: dict[int, str] = self.bb.done
        done[self.record.index] = "success"
        self.bb.done = done
        self.record.status = "success"
        self.record.finished_s = self.ctx.clock()
        return Status.SUCCESS


class WaitForAction(_StateLeaf):
    """Cross-branch dependency: RUNNING until action ``index`` has ended, FAILURE if it failed."""

    def __init__(self, name: str, ctx: ExecContext, index: int, record: ActionRecord | None) -> None:
        super().__init__(name, ctx, record)
        self.index = index

    def update(self) -> Status:
        if self.bb.done.get(self.index) == "success":
            return Status.SUCCESS
        other = self.ctx.records.get(self.index)
        if other is not None and other.status == "failure":
            if self.record is not None:
                self.record.fail(f"waited for action {self.index} ({other.label}), which failed")
            return Status.FAILURE
        self.feedback_message = f"waiting for action {self.index}"
        return Status.RUNNING


class RunMotion(py_trees.behaviour.Behaviour):
    """Runs an action's motion steps as primitives, one robot command per tick at most."""

    def __init__(self, name: str, ctx: ExecContext, action: PlanAction, record: ActionRecord) -> None:
        super().__init__(name=name)
        self.ctx, self.action, self.record = ctx, action, record
        self._steps: list[MotionStep] = []
        self._queue: list[Waypoint] = []
        self._current: Waypoint | None = None
        self._primitive: Primitive | None = None
        self._parked = False
        self._made_way = False

    def initialise(self) -> None:
        self._steps = list(self.action.steps)
        self._queue, self._current, self._primitive = [], None, None
        self._parked = self._made_way = False
        self.record.status = "running"
        self.record.started_s = self.ctx.clock()

    def _fail(self, reason: str) -> Status:
        self.record.fail(reason)
        self.feedback_message = reason
        log.info("action %d %s failed: %s", self.record.index, self.record.label, reason)
        robot = self.ctx.robot_for(self.record.arm)
        if robot is not None:
            robot.stop()
        if self.ctx.interlock is not None:
            self.ctx.interlock.ended(self.record.arm)
        self._current = None
        return Status.FAILURE

    def update(self) -> Status:
        if not self._steps and not self._queue and self._current is None:
            self.feedback_message = "done"
            return Status.SUCCESS  # nothing (left) to move: no robot needed
        robot = self.ctx.robot_for(self.record.arm)
        if robot is None:
            return self._fail(f"no robot is attached for arm {self.record.arm!r}")
        try:
            if self._current is not None:
                if not self._finished(robot):
                    return Status.RUNNING
                self._current = None
            return self._issue_next(robot)
        except PlantorvError as exc:
            return self._fail(exc.one_line())

    def _finished(self, robot: Robot) -> bool:
        wp = self._current
        assert wp is not None
        if wp.kind == "move":
            return robot.motion_done()
        state = robot.gripper_state()
        if state.fault:
            raise _Failure(f"gripper fault: {state.fault}")
        if state.moving:
            return False
        prim = self._primitive
        assert prim is not None
        if wp.kind == "grip" and not state.object_detected:
            raise _Failure(f"grasp missed: the gripper closed on {prim.object!r} without detecting an object")
        if wp.kind == "grip":
            self.ctx.held[self.record.arm] = prim.object
            if self.ctx.belief is not None and self.ctx.belief.measured_grip(prim.object, state.width_m):
                log.info("grasped %s: %.1f mm across the fingers", prim.object, state.width_m * 1000)
        if wp.kind == "release":
            self.ctx.held.pop(self.record.arm, None)
            if prim.kind == "place" and prim.place is not None and self.ctx.belief is not None:
                self.ctx.belief.moved(prim.object, prim.place.x, prim.place.y, prim.place.bottom_z, prim.place.yaw)
        return True

    def _issue_next(self, robot: Robot) -> Status:
        lock = self.ctx.interlock if self.ctx.interlock is not None and self.ctx.interlock.active else None
        if not self._queue and not self._steps and lock is not None and not self._parked and self._primitive is not None \
                and self.ctx.belief is not None:
            # Out of the shared space until the arm's next action (or for good).
            self._parked = True
            cfg = for_arm(self.ctx.motion, robot.limits, robot.T_world_base)
            tuck = lock.tuck_xy(self.record.arm, cfg.shoulder_xy_m, cfg.reach_min_m)
            self._queue = primitives.park(self.ctx.belief, self._primitive.end_pose, tuck, cfg)
        if not self._queue:
            if not self._steps:
                if lock is not None:
                    lock.ended(self.record.arm)
                self.feedback_message = "done"
                return Status.SUCCESS
            if self.ctx.belief is None:
                raise _Failure("no scene: execution needs the scene to compute targets")
            start = robot.tcp_pose() if self._primitive is None else self._primitive.end_pose
            cfg = for_arm(self.ctx.motion, robot.limits, robot.T_world_base)  # this arm's shoulder
            if self._primitive is None:
                # Check the whole action first (grasp yaw, a free place spot), so it fails before the arm moves.
                primitives.preview(self.ctx.belief.copy(), self._steps, start, cfg)
            self._primitive = primitives.build(self.ctx.belief, self._steps.pop(0), start, cfg)
            self.record.primitives.append(self._primitive)
            self._queue = list(self._primitive.waypoints)
        wp = self._queue.pop(0)
        if wp.kind == "move" and lock is not None:
            assert wp.pose is not None
            other = lock.blocker(self.record.arm, wp.pose)
            # Once per action: if the other arm still cannot pass with this one tucked, going back and forth
            # would only keep both waiting.
            if other is not None and not self._made_way and lock.way_back(self.record.arm) and self.ctx.belief is not None \
                    and (back := self._make_way(robot, lock)):
                self._made_way = True
                self._queue = [*back, wp, *self._queue]
                wp = self._queue.pop(0)
                assert wp.pose is not None
                other = lock.blocker(self.record.arm, wp.pose)
            if other is not None:
                self._queue.insert(0, wp)
                self.feedback_message = f"waiting for {other} to clear the way"
                return Status.RUNNING
        self._current = wp
        self.feedback_message = f"{wp.name} ({self._primitive.kind if self._primitive else ''})"
        if wp.kind == "move":
            assert wp.pose is not None
            robot.move_l(wp.pose, self.ctx.speed_m_s * wp.speed_scale, self.ctx.accel_m_s2)
        else:
            assert wp.width_m is not None
            robot.gripper_move(wp.width_m, speed=0.5, force=0.3)
        return Status.RUNNING

    def _make_way(self, robot: Robot, lock: Interlock) -> list[Waypoint]:
        """To the arm's tucked spot and back to here (two arms each waiting for the other to move); nothing
        when it is there already."""
        assert self.ctx.belief is not None
        cfg = for_arm(self.ctx.motion, robot.limits, robot.T_world_base)
        here = robot.tcp_pose()
        tuck = lock.tuck_xy(self.record.arm, cfg.shoulder_xy_m, cfg.reach_min_m)
        if float(np.hypot(here.position_m[0] - tuck[0], here.position_m[1] - tuck[1])) < TUCKED_M:
            return []
        out = primitives.park(self.ctx.belief, here, tuck, cfg)
        last = out[-1].pose
        assert last is not None
        back = primitives.park(self.ctx.belief, last, (float(here.position_m[0]), float(here.position_m[1])), cfg)[1:]
        log.info("%s makes way for the arm waiting for it", self.record.arm)
        return [w.model_copy(update={"name": "make way"}) for w in (*out, *back, Waypoint(name="make way", kind="move", pose=here))]

    def terminate(self, new_status: Status) -> None:
        # Preempted (timeout, guard, failed sibling) while a command is in flight: stop the arm.
        if new_status == Status.INVALID and self._current is not None:
            robot = self.ctx.robot_for(self.record.arm)
            if robot is not None:
                robot.stop()
            self._current = None
        if new_status == Status.INVALID and self.ctx.interlock is not None:
            self.ctx.interlock.ended(self.record.arm)


class _Failure(PlantorvError):
    """A motion failure inside the leaf (turned into FAILURE with this reason)."""


class ClockTimeout(py_trees.decorators.Decorator):
    """py_trees' Timeout on the robot's clock (simulated for sim/mock), recording why it fired."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration_s: float, ctx: ExecContext, record: ActionRecord) -> None:
        super().__init__(name=name, child=child)
        self.duration_s, self.ctx, self.record = duration_s, ctx, record
        self._deadline = 0.0

    def initialise(self) -> None:
        self._deadline = self.ctx.clock() + self.duration_s

    def update(self) -> Status:
        if self.decorated.status == Status.RUNNING and self.ctx.clock() > self._deadline:
            self.feedback_message = "timed out"
            tip = self.decorated.tip()
            doing = tip.feedback_message if tip is not None and tip.feedback_message.startswith("waiting for") else ""
            self.record.fail(f"timed out after {self.duration_s:.1f} s (the action's budget)" + (f" {doing}" if doing else ""))
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        return self.decorated.status


def over_all_guard(name: str, ctx: ExecContext, child: py_trees.behaviour.Behaviour, atoms: tuple[Atom, ...], record: ActionRecord) -> py_trees.behaviour.Behaviour:
    """Re-check the over-all conditions on every tick of the motion; a violation halts it."""
    key = f"{ctx.namespace}/atoms"

    def holds(blackboard: py_trees.blackboard.Client) -> bool:
        world: set[Atom] = blackboard.get(key)
        missing = [a for a in atoms if a not in world]
        if missing:
            record.fail(f"over-all condition {atoms_text(missing)} stopped holding")
            return False
        return True

    guard = py_trees.decorators.EternalGuard(name=name, child=child, condition=holds, blackboard_keys=[key])
    guard.over_all = atoms  # type: ignore[attr-defined]  # kept for the XML export
    return guard
