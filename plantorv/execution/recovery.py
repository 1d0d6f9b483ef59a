"""Setting down what an arm still holds when execution stops early.

A place refused before the arm went down (no free spot, a target out of reach, a stack the fingers
would touch) or an action cut short leaves the object in the closed gripper. The next photo cannot see
it there, so the closed loop would lose it. Unless the gripper reports a fault or has lost the object,
it is put down on a free table spot: the same search and motion primitive as a plan's ``put_down``,
through the same workspace checks as every other command, within a bounded time on the robot's clock.
"""

from __future__ import annotations

import time

from plantorv.errors import ExecutionError, PlantorvError
from plantorv.execution import primitives
from plantorv.execution.motion import MotionConfig, for_arm
from plantorv.execution.robot import Robot
from plantorv.execution.targets import Belief
from plantorv.logs import get_logger
from plantorv.model.plan import MotionStep

log = get_logger("execution")

BUDGET_S = 60.0  # robot-clock seconds a set-down may take (a place takes 10-20 s at the default speed)


def set_down(robot: Robot, belief: Belief, symbol: str, cfg: MotionConfig, speed_m_s: float,
             accel_m_s2: float, period_s: float) -> str | None:
    """Put ``symbol``, held by ``robot``'s closed gripper, down on a free table spot; a one-line note of
    what was done, or None when nothing is held. Raises :class:`ExecutionError` when it cannot be done."""
    state = robot.gripper_state()
    if state.fault:
        raise ExecutionError(f"{symbol!r} is still in the gripper, which reports a fault ({state.fault}); take it out by hand")
    if not state.object_detected:
        return None
    arm_cfg = for_arm(cfg, robot.limits, robot.T_world_base)
    prim = primitives.build(belief, MotionStep(kind="place", object=symbol, target_kind="table"), robot.tcp_pose(), arm_cfg)
    deadline = robot.clock() + BUDGET_S
    for wp in prim.waypoints:
        if wp.kind == "move":
            assert wp.pose is not None
            robot.move_l(wp.pose, speed_m_s * wp.speed_scale, accel_m_s2)
        else:
            assert wp.width_m is not None
            robot.gripper_move(wp.width_m, speed=0.5, force=0.3)
        while not (robot.motion_done() if wp.kind == "move" else not robot.gripper_state().moving):
            if robot.clock() > deadline:
                robot.stop()
                raise ExecutionError(f"setting {symbol!r} down took longer than {BUDGET_S:.0f} s; it may still be in the gripper")
            if robot.simulated:
                robot.advance(period_s)
            else:
                time.sleep(period_s)
    assert prim.place is not None
    belief.moved(symbol, prim.place.x, prim.place.y, prim.place.bottom_z, prim.place.yaw)
    note = f"{symbol} was still in the gripper: put down on the table at ({prim.place.x:.3f}, {prim.place.y:.3f})"
    log.info("%s", note)
    return note


def set_down_all(held: dict[str, str], robots: dict[str, Robot], belief: Belief | None, cfg: MotionConfig,
                 speed_m_s: float, accel_m_s2: float, period_s: float) -> list[str]:
    """:func:`set_down` for every arm that holds an object; notes, including why one could not be."""
    notes: list[str] = []
    for arm, symbol in sorted(held.items()):
        robot = robots.get(arm)
        if robot is None or belief is None:
            continue
        try:
            note = set_down(robot, belief, symbol, cfg, speed_m_s, accel_m_s2, period_s)
        except PlantorvError as exc:
            note = f"{symbol} is still in the gripper of {arm}: {exc.one_line()}"
            log.warning("%s", note)
        if note:
            notes.append(note)
    return notes
