"""Two simulated arms on one table stop when their bodies touch (plantorv.geometry.arm_body)."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest

from plantorv.errors import RobotError
from plantorv.execution.arms import sim_robots
from plantorv.execution.interlock import Interlock
from plantorv.execution.poses import TcpPose
from plantorv.execution.runner import execute_plan
from plantorv.execution.sim_robot import SimRobot
from plantorv.geometry.arm_body import arm_capsules, clearance, segment_distance
from plantorv.model.plan import Plan
from plantorv.model.symbolic import Arm
from plantorv.model.transform import Transform
from plantorv.sim.scenes import load_world
from plantorv.sim.world import World
from tests.execution.execfixtures import move_to_tray, scene_from_world, symbolic


def _facing_pair(gap_m: float = 0.6) -> tuple[SimRobot, SimRobot]:
    world = World(name="two-arms")
    c, s = math.cos(math.pi), math.sin(math.pi)
    a = SimRobot(world)
    b = SimRobot(world, T_world_base=Transform.from_rt(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                                                       np.array([gap_m, 0.0, 0.0])))
    a.name_in_plan, b.name_in_plan = "arm1", "arm2"
    a.peers, b.peers = (b,), (a,)
    a.setup()
    b.setup()
    return a, b


def _run(robot: SimRobot, pose: TcpPose) -> None:
    robot.move_l(pose, 0.25, 0.5)
    for _ in range(4000):
        robot.advance(0.02)
        if robot.motion_done():
            return
    raise AssertionError("the motion did not end")


def test_segment_distance_matches_hand_cases() -> None:
    o, x = np.zeros(3), np.array([1.0, 0.0, 0.0])
    assert segment_distance(o, x, np.array([0.5, 1.0, 0.0]), np.array([0.5, 2.0, 0.0])) == pytest.approx(1.0)
    assert segment_distance(o, x, np.array([0.5, -1.0, 0.3]), np.array([0.5, 1.0, 0.3])) == pytest.approx(0.3)  # crossing above
    assert segment_distance(o, x, np.array([2.0, 0.0, 0.0]), np.array([3.0, 0.0, 0.0])) == pytest.approx(1.0)  # collinear
    assert segment_distance(o, o, np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 2.0])) == pytest.approx(2.0)  # two points


def test_facing_arms_at_home_are_clear_and_the_gripper_hangs_from_the_flange() -> None:
    a, b = _facing_pair()
    gap, _, _ = clearance(a.body(), b.body())
    assert 0.05 < gap < 0.3
    caps = arm_capsules(a._joint_positions() or (), np.eye(4), 0.15)
    assert len(caps) == 7 and caps[-1][0][2] > caps[-1][1][2]  # the gripper hangs down from the flange


def _shifted(pose: TcpPose, dx: float, dy: float, dz: float) -> TcpPose:
    x, y, z, rx, ry, rz = pose.T_base_tcp_ur
    return TcpPose(T_base_tcp_ur=(x + dx, y + dy, z + dz, rx, ry, rz))


def test_reaching_into_the_other_arm_is_a_protective_stop_naming_it() -> None:
    a, b = _facing_pair()
    # arm2 reaches to where arm1's gripper is (plan frame): the bodies meet on the way
    x, y, z = a.tcp_pose().T_base_tcp_ur[:3]
    here = b.tcp_pose()
    with pytest.raises(RobotError, match=r"protective stop: its .+ hit arm1's .+ \(overlap \d+ mm\)"):
        _run(b, _shifted(here, x - here.T_base_tcp_ur[0], y - here.T_base_tcp_ur[1], z - here.T_base_tcp_ur[2]))
    assert clearance(a.body(), b.body())[0] < 0.0  # stopped where it touched, not through


def test_arms_working_apart_move_freely() -> None:
    a, b = _facing_pair()
    _run(a, _shifted(a.tcp_pose(), 0.0, 0.1, -0.05))
    _run(b, _shifted(b.tcp_pose(), 0.0, -0.1, -0.05))
    assert clearance(a.body(), b.body())[0] > 0.05


def _crossing_plan() -> tuple[Plan, World]:
    """The default 'trays' scene with a second arm across the table, both arms starting at once on moves
    whose paths cross (what LPG planned for it): arm1 takes the green block (on arm2's side) to the green
    tray, arm2 the red block (on arm1's side) to the red tray."""
    w = load_world("sim:demo:trays")
    state = symbolic(w).model_copy(update={"arms": (Arm(symbol="arm1"), Arm(symbol="arm2", base_position_m=(0.566, 0.054, 0.0)))})
    return Plan(domain="tray-sorting", state=state, actions=(
        move_to_tray(0, "green_block", "green_tray", 0.0, arm="arm1"),
        move_to_tray(1, "red_block", "red_tray", 0.0, arm="arm2"),
    )), w


def test_two_arms_whose_paths_cross_take_turns_instead_of_colliding(caplog: pytest.LogCaptureFixture) -> None:
    plan, w = _crossing_plan()
    with caplog.at_level(logging.INFO, logger="plantorv.execution"):
        report = execute_plan(plan, scene_from_world(w), sim_robots(plan, w), speed=0.25)
    assert report.success, report.summary()
    assert w.get("green_block").support == "green_tray" and w.get("red_block").support == "red_tray"
    assert any("waits: its move would come within" in r.getMessage() for r in caplog.records)
    assert w.problems() == []


def test_without_the_interlock_the_same_plan_is_a_protective_stop() -> None:
    """What the interlock prevents: the simulator stops an arm whose body runs into the other."""
    from plantorv.execution import runner

    plan, w = _crossing_plan()
    original = runner.Interlock
    try:
        runner.Interlock = _Inert  # type: ignore[misc, assignment]
        report = execute_plan(plan, scene_from_world(w), sim_robots(plan, w), speed=0.25)
    finally:
        runner.Interlock = original  # type: ignore[misc]
    assert not report.success and "hit arm" in (report.reason or "")


class _Inert(Interlock):
    @property
    def active(self) -> bool:
        return False


def _sampled_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Brute force: the closest of 801 points along each segment."""
    u = np.linspace(0.0, 1.0, 801)[:, None]
    a, b = p1 + u * (q1 - p1), p2 + u * (q2 - p2)
    return float(np.min(np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)))


def test_the_batched_clearance_matches_brute_force_distances() -> None:
    rng = np.random.default_rng(3)
    a = [(rng.normal(size=3), rng.normal(size=3), 0.05) for _ in range(6)] + [(np.ones(3), np.ones(3), 0.02)]
    b = [(rng.normal(size=3), rng.normal(size=3), 0.03) for _ in range(5)] + [(np.zeros(3), np.zeros(3), 0.01)]
    gap, i, j = clearance(a, b)
    slow = min((_sampled_distance(p1, q1, p2, q2) - r1 - r2, k, m)
               for k, (p1, q1, r1) in enumerate(a) for m, (p2, q2, r2) in enumerate(b))
    assert gap == pytest.approx(slow[0], abs=5e-3) and gap <= slow[0] + 1e-9 and (i, j) == slow[1:]
