"""Robots report their joint angles (perception keeps the arm's links out of the objects with them)."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.errors import RobotNotConnectedError
from plantorv.execution import kinematics
from plantorv.execution.mock import MockRobot
from plantorv.execution.motion import ROBOTIQ_2F85_TCP_OFFSET_M
from plantorv.execution.runner import execute_plan
from plantorv.execution.sim_robot import SimRobot
from tests.execution.execfixtures import scene_from_world, sort_plan, sort_world


def _tool() -> np.ndarray:
    t = np.eye(4)
    t[2, 3] = ROBOTIQ_2F85_TCP_OFFSET_M
    return t


@pytest.mark.parametrize("kind", ["sim", "mock"])
def test_joint_positions_follow_the_tool(kind: str) -> None:
    w = sort_world()
    robot = SimRobot(w) if kind == "sim" else MockRobot()
    with pytest.raises(RobotNotConnectedError):
        robot.joint_positions()
    try:
        report = execute_plan(sort_plan(w), scene_from_world(w), robot, speed=0.25)  # type: ignore[arg-type]
        robot.setup()  # execute_plan closes what it opened; read the end state on a fresh connection
        q = robot.joint_positions()
        tcp = robot.tcp_pose().transform().matrix()
    finally:
        robot.close()
    assert report.success, report.summary()
    assert q is not None and len(q) == 6
    fk = kinematics.forward(q, _tool())
    assert np.allclose(fk[:3, 3], tcp[:3, 3], atol=2e-3), (fk[:3, 3], tcp[:3, 3])
