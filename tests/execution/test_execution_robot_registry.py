"""Robots come from the backend registry like every other kind (issue #16): ``--robot KIND[:REST]`` names a
registered ``robot`` backend whose ``from_spec`` reads the rest; a robot added at run time works the same."""

from __future__ import annotations

from typing import Any

import pytest

from plantorv import registry
from plantorv.errors import UnknownBackendError
from plantorv.execution.inputs import make_robot
from plantorv.execution.mock import MockRobot
from plantorv.execution.ur3 import UR3Robot


class _LabArm(MockRobot):
    name = "lab"
    seen: str = ""

    @classmethod
    def from_spec(cls, rest: str, *, world: Any = None, limits: Any = None) -> _LabArm:
        robot = cls(None, limits)
        robot.seen = rest
        return robot


def test_the_shipped_robots_come_from_the_registry() -> None:
    assert {"sim", "mock", "ur3"} <= set(registry.names("robot"))
    ur3 = make_robot("ur3://192.0.2.7")
    assert isinstance(ur3, UR3Robot) and ur3.host == "192.0.2.7"
    assert isinstance(make_robot("mock"), MockRobot)


def test_a_robot_registered_at_run_time_is_made_from_its_spec(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(registry._EXTRA, ("robot", "lab"), registry.BackendSpec(
        "robot", "lab", __name__, "_LabArm", "a test arm"))
    robot = make_robot("lab:bench-3")
    assert isinstance(robot, _LabArm) and robot.seen == "bench-3"


def test_an_unknown_robot_names_the_registered_ones() -> None:
    with pytest.raises(UnknownBackendError, match=r"unknown robot 'kuka://x'.*robot backends: sim, mock, ur3"):
        make_robot("kuka://x")
