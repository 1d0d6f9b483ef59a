"""What every leaf of a compiled tree shares: the robots, the belief, per-action records, the clock.

The symbolic world state itself lives on the py_trees blackboard (a set of atoms under the tree's
own namespace) so it can be inspected with py_trees' blackboard tools; everything that is not plain
data (robot drivers, the belief about object positions) lives here.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

from plantorv.execution.interlock import Interlock
from plantorv.execution.motion import MotionConfig
from plantorv.execution.primitives import Primitive
from plantorv.execution.robot import Robot
from plantorv.execution.targets import Belief

ActionStatus = Literal["pending", "running", "success", "failure", "halted"]
_NAMESPACES = itertools.count(1)
_FAILURES = itertools.count(1)


def new_namespace() -> str:
    """A blackboard namespace of its own per compiled tree (the blackboard is process-wide)."""
    return f"/plantorv/tree{next(_NAMESPACES)}"


@dataclass
class ActionRecord:
    index: int
    label: str
    arm: str
    status: ActionStatus = "pending"
    reason: str | None = None
    started_s: float | None = None
    finished_s: float | None = None
    primitives: list[Primitive] = field(default_factory=list)
    failure_order: int = 0  # which failure of the run this was (the smallest is the cause)

    def fail(self, reason: str) -> None:
        # The first reason is the cause; later ones (halts, stops) are consequences.
        if self.status != "failure":
            self.status = "failure"
            self.reason = reason
            self.failure_order = next(_FAILURES)


@dataclass
class ExecContext:
    namespace: str
    robots: dict[str, Robot] = field(default_factory=dict)
    belief: Belief | None = None
    motion: MotionConfig = field(default_factory=MotionConfig)
    speed_m_s: float = 0.1
    accel_m_s2: float = 0.5
    records: dict[int, ActionRecord] = field(default_factory=dict)
    clock: Callable[[], float] = time.monotonic
    held: dict[str, str] = field(default_factory=dict)  # arm → the object its closed gripper holds
    interlock: Interlock | None = None  # two or more arms: the shared space (see execution.interlock)

    def robot_for(self, arm: str) -> Robot | None:
        return self.robots.get(arm)
