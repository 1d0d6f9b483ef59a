"""moveL is a straight line: the sim follows it, the safety layer checks it, traverses go round the base."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plantorv.errors import SafetyError
from plantorv.execution import kinematics
from plantorv.execution.mock import MockRobot
from plantorv.execution.motion import MotionConfig, for_arm
from plantorv.execution.poses import TcpPose, matrix_to_rotvec
from plantorv.execution.robot import Robot
from plantorv.execution.runner import dry_run, execute_plan
from plantorv.execution.safety import SafetyLimits
from plantorv.execution.sim_robot import SimRobot
from plantorv.execution.traverse import closest_approach, route
from plantorv.model.plan import Plan
from plantorv.model.transform import Transform
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.world import World
from tests.execution.execfixtures import block, move_to_tray, scene_from_world, symbolic, tray


def _run_to(robot: SimRobot, pose: TcpPose) -> None:
    robot.move_l(pose, 0.25, 1.2)
    while not robot.motion_done():
        robot.advance(0.05)


def test_sim_movel_keeps_the_tcp_on_the_straight_line() -> None:
    robot = SimRobot()
    robot.setup()
    _run_to(robot, TcpPose.top_down(0.279, 0.236, 0.16, 0.3))
    start = robot.tcp_pose()
    target = TcpPose.top_down(0.089, -0.277, 0.16, -1.0)  # the soak traverse that swung into a bottle
    p0, d = start.position_m, target.position_m - start.position_m
    robot.move_l(target, 0.25, 1.2)
    dev, ticks = 0.0, 0
    while not robot.motion_done():
        robot.advance(0.002)
        ticks += 1
        p = robot.tcp_pose().position_m
        s = float(np.clip((p - p0) @ d / (d @ d), 0.0, 1.0))
        dev = max(dev, float(np.linalg.norm(p - (p0 + s * d))))
    assert ticks > 100
    assert dev < 1e-3, f"TCP left the straight line by {dev * 1000:.2f} mm"
    assert robot.tcp_pose().position_m == pytest.approx(target.position_m, abs=1e-4)
    rel = target.rotation.T @ robot.tcp_pose().rotation
    assert np.linalg.norm(matrix_to_rotvec(rel)) < 1e-3
    # What the old joint-space interpolation did halfway: far off the line (the test could fail).
    tool = np.eye(4)
    tool[2, 3] = 0.174
    q0 = kinematics.inverse(start.transform().matrix(), kinematics.UR3_HOME_Q, tool)
    assert q0 is not None
    q1 = kinematics.inverse(target.transform().matrix(), q0, tool)
    assert q1 is not None
    q1 = q0 + (q1 - q0 + math.pi) % (2 * math.pi) - math.pi
    mid = kinematics.forward((q0 + q1) / 2.0, tool)[:3, 3]
    assert float(np.linalg.norm(mid - (p0 + d / 2.0))) > 0.02


def test_sim_refuses_a_line_that_leaves_the_reachable_space_before_moving() -> None:
    # Both ends are reachable, but the line passes 0.05 m from the shoulder axis, where the chain cannot
    # fold the tool down. The safety layer's path check would refuse it first: switch that off to reach
    # the sim's own check, which solves the whole line before anything moves.
    robot = SimRobot(limits=SafetyLimits(reach_min_m=0.0))
    robot.setup()
    _run_to(robot, TcpPose.top_down(0.05, 0.30, 0.16))
    before = robot.tcp_pose().position_m
    with pytest.raises(SafetyError, match=r"straight line there (leaves the UR3's reachable space|crosses a singularity)"):
        robot.move_l(TcpPose.top_down(0.05, -0.30, 0.16), 0.25, 1.2)
    assert robot.motion_done()
    robot.advance(1.0)
    assert robot.tcp_pose().position_m == pytest.approx(before, abs=1e-9)


def _soak_world() -> World:
    w = World(name="soak")
    w.add(block("b", "green", 0.279, 0.236))
    w.add(tray("t", "green", 0.089, -0.277))
    w.add(SimObject(id="bottle", name="brown bottle", kind="cylinder", color="brown", rgb=PALETTE["brown"],
                    size_m=(0.075, 0.075, 0.20), x=0.2845, y=-0.1931))  # 0.154 m off the line, under the joint-space arc
    return w


def _plan(w: World, obj: str, dest: str) -> Plan:
    return Plan(domain="tray-sorting", actions=(move_to_tray(0, obj, dest, 0.0),), state=symbolic(w),
                symbols={o.id: o.id for o in w.objects})


class _JointSpaceSim(SimRobot):
    """The old simulator: joints interpolated straight from start to end (a two-sample path)."""

    def _line_joints(self, start: np.ndarray, target: np.ndarray, pose: TcpPose) -> np.ndarray:
        q1 = kinematics.inverse(target, self._q, self._tool)
        assert q1 is not None
        return np.array([self._q, self._q + (q1 - self._q + math.pi) % (2 * math.pi) - math.pi])


def test_traverse_past_a_tall_bottle_off_the_line_no_longer_hits_it() -> None:
    w = _soak_world()
    report = execute_plan(_plan(w, "b", "t"), scene_from_world(w), SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    assert w.get("b").support == "t" and w.get("bottle").support == "table"
    # Before: the arc of a joint-space move swept the fingers through the bottle.
    w = _soak_world()
    report = execute_plan(_plan(w, "b", "t"), scene_from_world(w), _JointSpaceSim(w), speed=0.25)
    assert not report.success
    assert "a finger hit 'bottle'" in (report.reason or "")


def _across_the_base(robot: Robot) -> TcpPose:
    robot.setup()
    assert robot.tcp_pose().position_m[:2] == pytest.approx((0.25, 0.0), abs=1e-3)
    return TcpPose.top_down(-0.20, 0.10, 0.16)  # valid itself; the line from (0.25, 0) passes 0.054 m from the axis


@pytest.mark.parametrize("backend", ["mock", "sim"])
def test_a_line_through_the_inner_radius_is_refused_with_nothing_sent(backend: str) -> None:
    if backend == "mock":
        robot: Robot = MockRobot()
    else:
        q = kinematics.inverse(TcpPose.top_down(0.25, 0.0, 0.16).transform().matrix(), kinematics.UR3_HOME_Q, _tool())
        assert q is not None
        robot = SimRobot(home_q=tuple(float(v) for v in q))
    target = _across_the_base(robot)
    assert SafetyLimits().violation(target) is None
    try:
        with pytest.raises(SafetyError) as exc:
            robot.move_l(target, 0.1, 0.5)
        msg = str(exc.value)
        assert "\n" not in msg and "shoulder axis" in msg and "minimum reach 0.120 m" in msg and "nothing was sent" in msg
        assert "(0.0" in msg or "(-0.0" in msg  # the closest point is named
        assert not any(c.startswith("moveL") for c in robot.commands)
        if isinstance(robot, MockRobot):
            assert not any(name == "moveL" for name, _ in robot.controller.calls)
        # Moving away from the axis (or round it) is allowed.
        robot.move_l(TcpPose.top_down(0.30, 0.05, 0.16), 0.1, 0.5)
        assert sum(c.startswith("moveL") for c in robot.commands) == 1
    finally:
        robot.close()


def _tool() -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = 0.174
    return t


def test_path_check_allows_backing_out_from_inside_the_inner_radius() -> None:
    lim = SafetyLimits()
    inside = TcpPose.top_down(0.05, 0.05, 0.16)
    assert lim.path_violation(inside, TcpPose.top_down(0.30, 0.30, 0.16)) is None
    assert lim.path_violation(TcpPose.top_down(0.2, -0.2, 0.16), TcpPose.top_down(0.2, 0.2, 0.16)) is None
    assert lim.path_violation(TcpPose.top_down(0.05, -0.3, 0.16), TcpPose.top_down(0.05, 0.3, 0.16)) is not None


def _via_world(tall: bool) -> World:
    w = World(name="via")
    w.add(block("b", "red", 0.05, 0.25))
    w.add(tray("t", "red", 0.05, -0.25))
    if tall:  # beside the detour, far from the straight line
        w.add(SimObject(id="post", name="grey box", kind="block", color="grey", rgb=PALETTE["grey"], size_m=(0.04, 0.04, 0.12),
                        x=0.31, y=0.0))
    return w


def test_a_traverse_across_the_base_gets_a_via_point_and_every_leg_passes_the_path_check() -> None:
    lim = SafetyLimits()
    for tall in (False, True):
        w = _via_world(tall)
        (_, prims), = dry_run(_plan(w, "b", "t"), scene_from_world(w))
        pick, place = prims
        assert [wp.name for wp in pick.waypoints] == ["rise", "traverse", "open", "approach", "descend", "close", "retreat"]
        names = [wp.name for wp in place.waypoints]
        assert names[:2] == ["rise", "via"] and names[-5:] == ["traverse", "approach", "descend", "open", "retreat"]
        moves = [wp.pose for wp in place.waypoints if wp.pose is not None]
        rise, *vias, traverse = moves[: names.index("traverse") + 1]
        assert lim.path_violation(rise, traverse) is not None  # the straight traverse would have been refused
        legs = [rise, *vias, traverse]
        for a, b in zip(legs, legs[1:], strict=False):
            assert lim.path_violation(a, b) is None
            assert closest_approach(tuple(a.position_m[:2]), tuple(b.position_m[:2]), (0.0, 0.0)) >= 0.17 - 1e-3
        assert {round(float(p.position_m[2]), 6) for p in legs} == {round(float(rise.position_m[2]), 6)}
        if tall:  # the post is under a detour leg only: the transit height clears it anyway
            assert float(traverse.position_m[2]) >= 0.12 + 0.03 + 0.02
        # And the sim carries it out, via and all.
        report = execute_plan(_plan(w, "b", "t"), scene_from_world(w), SimRobot(w), speed=0.25)
        assert report.success, report.summary()
        assert w.get("b").support == "t"


def test_route_keeps_a_clear_line_and_uses_the_arm_shoulder() -> None:
    cfg = MotionConfig()
    assert route((0.3, 0.2), (0.3, -0.2), cfg) == [(0.3, 0.2), (0.3, -0.2)]
    pts = route((0.05, 0.25), (0.05, -0.25), cfg)
    assert len(pts) >= 3 and all(math.hypot(*p) <= 0.46 for p in pts)
    # A second arm across the table: its shoulder, not the plan frame's origin, is what the line avoids.
    other = for_arm(cfg, SafetyLimits(), Transform.from_rt(np.diag([-1.0, -1.0, 1.0]), np.array([0.6, 0.0, 0.0])))
    assert other.shoulder_xy_m == pytest.approx((0.6, 0.0))
    assert route((0.05, 0.25), (0.05, -0.25), other) == [(0.05, 0.25), (0.05, -0.25)]
    assert len(route((0.55, 0.25), (0.55, -0.25), other)) >= 3
