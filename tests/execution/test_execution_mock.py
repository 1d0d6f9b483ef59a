"""The ur3 driver against fake ur_rtde modules and a fake 63352 gripper server; bounded connection
against a silent listener with the real ur_rtde."""

from __future__ import annotations

import socket
import time

import pytest

from plantorv.errors import ConfigError, RobotError
from plantorv.execution.gripper import RobotiqGripper
from plantorv.execution.mock import FakeController, FakeGripperServer, MockFaults, MockRobot
from plantorv.execution.runner import execute_plan
from plantorv.execution.ur3 import UR3Robot
from plantorv.model.plan import Plan
from tests.execution.execfixtures import scene_from_world, sort_plan, sort_world

MOTION = {"moveL", "moveJ", "speedL", "servoL"}


def _one_action_plan() -> tuple[Plan, object]:
    w = sort_world()
    plan = sort_plan(w)
    return plan.model_copy(update={"actions": plan.actions[:1], "orderings": ()}), scene_from_world(w)


def _calls(robot: MockRobot) -> list[str]:
    return [c[0] for c in robot.controller.calls if c[0] != "getAsyncOperationProgress"]


def test_exact_ur_rtde_sequence_for_pick_and_place() -> None:
    plan, scene = _one_action_plan()
    robot = MockRobot()
    try:
        report = execute_plan(plan, scene, robot, speed=0.2)  # type: ignore[arg-type]
    finally:
        robot.close()
    assert report.success, report.summary()
    calls = robot.controller.calls
    names = _calls(robot)
    assert names[:4] == ["RTDEReceiveInterface", "RTDEControlInterface", "isProgramRunning", "setTcp"]
    assert calls[3] == ("setTcp", ((0.0, 0.0, 0.174, 0.0, 0.0, 0.0),))
    assert names[4:] == ["moveL"] * 10 + ["stopScript", "disconnect", "receive.disconnect"]
    moves = [c for c in calls if c[0] == "moveL"]
    assert all(c[1][3] is True for c in moves)  # asynchronous=True: update() never blocks
    assert [round(c[1][2], 3) for c in moves] == [0.5] * 10
    assert [round(c[1][1], 3) for c in moves] == [0.2, 0.2, 0.2, 0.06, 0.2, 0.2, 0.2, 0.2, 0.06, 0.2]
    heights = [c[1][0][2] for c in moves]
    assert heights[0] == heights[1] == 0.16 and heights[3] < heights[2] and heights[4] == heights[2]
    # Gripper: activation, then open → close → open, each GTO after its target; object detection read back.
    sets = [line for line in robot.gripper_log if line.startswith("SET")]
    assert sets[:2] == ["SET ACT 0", "SET ACT 1"]
    gto = [line for line in sets if line.endswith("GTO 1")]
    # open to 76 mm (40 mm block + 36: nothing near), close, open to the measured width + 36
    assert [line.split()[2] for line in gto] == ["28", "255", "27"]
    after_close = robot.gripper_log[robot.gripper_log.index(gto[1]):]
    assert "GET OBJ" in after_close  # the grasp is judged by object detection, not by the command
    assert report.commands.count("stop") == 0


def test_gripper_protocol_lines() -> None:
    ctl = FakeController(MockFaults())
    server = FakeGripperServer(ctl).start()
    try:
        g = RobotiqGripper("127.0.0.1", server.port, timeout_s=1.0)
        g.setup()
        g.activate(timeout_s=1.0)
        g.move(0.0, 0.5, 0.3)
        assert g.state().moving
        ctl.now += 1.0
        s = g.state()
        assert not s.moving and s.object_detected and s.width_m == pytest.approx(0.04, abs=0.001)
        g.close()
        assert server.log[:4] == ["GET STA", "SET ACT 0", "SET ACT 1", "GET STA"]
        assert "SET POS 255 SPE 128 FOR 76 GTO 1" in server.log
        assert {"GET OBJ", "GET FLT", "GET PRE", "GET POS"} <= set(server.log)
    finally:
        server.stop()


@pytest.mark.parametrize(
    ("fault", "needle"),
    [
        ("drop", "lost the connection"),
        ("protective_stop", "protective stop"),
        ("missed_grasp", "grasp missed"),
        ("gripper_fault", "major fault 0x0B"),
    ],
)
def test_each_fault_stops_the_arm_with_a_clear_error_and_no_motion_after(fault: str, needle: str) -> None:
    plan, scene = _one_action_plan()
    robot = MockRobot(fault)
    try:
        report = execute_plan(plan, scene, robot, speed=0.2)  # type: ignore[arg-type]
    finally:
        robot.close()
    assert not report.success
    assert needle in (report.reason or ""), report.reason
    names = _calls(robot)
    first_stop = names.index("stopL")
    assert not MOTION & set(names[first_stop:])
    assert "stop" in report.commands


def test_refused_connection_fails_fast_and_clearly() -> None:
    robot = MockRobot("refused")
    t0 = time.monotonic()
    with pytest.raises(RobotError, match="Connection refused"):
        robot.setup()
    assert time.monotonic() - t0 < 2.0
    assert not robot.connected and robot.controller.calls == []


def test_silent_port_is_bounded() -> None:
    robot = MockRobot("silent", connect_timeout_s=0.3)
    t0 = time.monotonic()
    with pytest.raises(RobotError, match="did not answer within 0.3 s"):
        robot.setup()
    assert time.monotonic() - t0 < 2.0
    assert not robot.connected


def test_real_ur_rtde_against_a_silent_listener_is_bounded() -> None:
    pytest.importorskip("rtde_receive")
    host = "127.0.0.29"
    listener = socket.socket()
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listener.bind((host, 30004))
    except OSError:
        pytest.skip("cannot bind 127.0.0.29:30004 here")
    listener.listen(4)
    try:
        robot = UR3Robot(host, connect_timeout_s=0.5)
        t0 = time.monotonic()
        with pytest.raises(RobotError, match="did not answer"):
            robot.setup()
        assert time.monotonic() - t0 < 3.0
    finally:
        listener.close()


def test_real_ur_rtde_closed_port_is_refused_fast() -> None:
    pytest.importorskip("rtde_receive")
    robot = UR3Robot("127.0.0.31", connect_timeout_s=0.5)
    with pytest.raises(RobotError, match="cannot reach 127.0.0.31:30004"):
        robot.setup()


def test_unknown_fault_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="unknown mock fault 'bogus'"):
        MockRobot("bogus")


def test_a_move_not_yet_running_is_not_taken_as_done() -> None:
    robot = MockRobot()
    robot.setup()
    try:
        from plantorv.execution.poses import TcpPose

        robot.move_l(TcpPose.top_down(0.3, 0.05, 0.12), 0.2, 1.0)
        assert not robot.motion_done()  # the first poll still shows the previous idle value
        polls = 0
        while not robot.motion_done():
            robot.advance(0.05)
            polls += 1
        assert polls > 3
        assert robot.tcp_pose().position_m == pytest.approx((0.3, 0.05, 0.12), abs=1e-9)
    finally:
        robot.close()
