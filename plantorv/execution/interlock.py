"""Two or more arms over one table: a move starts only when the arm's body along it keeps clear of the others.

A plan's tray and region locks keep two arms from working over the same spot, but not their links from
meeting while they traverse (two arms facing each other across the table cross paths on the way to
their first picks). Before each straight tool move the motion leaf asks :meth:`Interlock.blocker`: the
arm's body is swept along the move (inverse kinematics at a few points of the line, each pose as
capsules, :mod:`plantorv.geometry.arm_body`) and compared with every other arm's claim — the sweep of
the move it is making, else its body where it stands. Closer than :data:`MARGIN_M` and the leaf waits
(RUNNING, never blocking). Two arms waiting on each other: the one later in name order first draws back
to its tucked spot (:meth:`tuck_xy`: just outside its inner reach, towards where it started) and returns.
In a plan with more than one arm each action ends with the arm tucked, so an arm between actions — or
waiting for another arm's action — stands out of the shared space.

Robots that do not report joint angles are not checked (the mock without joints); a single arm never is.
"""

from __future__ import annotations

import numpy as np

from plantorv.errors import PlantorvError
from plantorv.execution import kinematics
from plantorv.execution.motion import ROBOTIQ_2F85_TCP_OFFSET_M
from plantorv.execution.poses import TcpPose
from plantorv.execution.robot import Robot
from plantorv.geometry import arm_body
from plantorv.logs import get_logger

log = get_logger("execution")

MARGIN_M = 0.02  # kept between two arms' bodies (the capsules already cover the links' tubes)
TUCK_BEYOND_M = 0.06  # the tucked spot lies this far beyond the inner reach radius (traverses keep 0.05)
SAMPLES = 6  # points along a straight move at which the body is placed


class Interlock:
    """The shared space of the arms of one execution."""

    def __init__(self, robots: dict[str, Robot], tcp_offset_m: float = ROBOTIQ_2F85_TCP_OFFSET_M) -> None:
        self.robots = robots
        self._tool = np.eye(4)
        self._tool[2, 3] = tcp_offset_m
        self._flight: dict[str, list[arm_body.Capsule]] = {}  # arm → the sweep of the move it is making
        self.waiting: dict[str, str] = {}  # arm → the arm it waits for
        self._home: dict[str, TcpPose] = {}
        self._swept: dict[str, tuple[tuple[float, ...], list[arm_body.Capsule] | None]] = {}  # arm → (key, sweep)

    @property
    def active(self) -> bool:
        return len(self.robots) > 1

    def _base(self, robot: Robot) -> np.ndarray:
        return np.eye(4) if robot.T_world_base is None else robot.T_world_base.matrix()

    def _joints(self, arm: str) -> np.ndarray | None:
        q = self.robots[arm].joint_positions()
        return None if q is None else np.asarray(q, dtype=float)

    def home(self, arm: str) -> TcpPose:
        """Where ``arm`` was when the interlock first saw it (plan frame)."""
        if arm not in self._home:
            self._home[arm] = self.robots[arm].tcp_pose()
        return self._home[arm]

    def tuck_xy(self, arm: str, shoulder_xy: tuple[float, float], reach_min_m: float) -> tuple[float, float]:
        """Where ``arm`` draws back to: over the line from its shoulder to where it started, just outside
        its inner reach (plan frame)."""
        sx, sy = shoulder_xy
        hx, hy = (float(v) for v in self.home(arm).position_m[:2])
        d = float(np.hypot(hx - sx, hy - sy))
        r = reach_min_m + TUCK_BEYOND_M
        if d < 1e-6:
            return sx + r, sy
        return sx + (hx - sx) * r / d, sy + (hy - sy) * r / d

    def body(self, arm: str) -> list[arm_body.Capsule] | None:
        q = self._joints(arm)
        return None if q is None else arm_body.arm_capsules(q, self._base(self.robots[arm]), float(self._tool[2, 3]))

    def sweep(self, arm: str, target: TcpPose) -> list[arm_body.Capsule] | None:
        """The body of ``arm`` at points of the straight move from where it is to ``target`` (plan frame)."""
        robot = self.robots[arm]
        q = self._joints(arm)
        if q is None:
            return None
        base = self._base(robot)
        start, end = robot.tcp_pose().position_m, target.position_m
        caps = arm_body.arm_capsules(q, base, float(self._tool[2, 3]))
        inv = np.linalg.inv(base)
        for s in np.linspace(0.0, 1.0, SAMPLES)[1:]:
            pose = target.transform().matrix().copy()
            pose[:3, 3] = start + s * (end - start)
            solved = kinematics.inverse(inv @ pose, q, self._tool)
            if solved is None:
                continue  # the move itself will refuse an unreachable pose
            q = solved
            caps += arm_body.arm_capsules(q, base, float(self._tool[2, 3]))
        return caps

    def blocker(self, arm: str, target: TcpPose) -> str | None:
        """The arm whose claim the move of ``arm`` to ``target`` would come within :data:`MARGIN_M` of
        (None: clear, and the move is claimed)."""
        if not self.active:
            return None
        for other in list(self._flight):  # an arm whose move has ended no longer claims its sweep
            if self._move_ended(other):
                del self._flight[other]
        for a in self.robots:  # before any arm has moved: where each starts sets its tucked spot
            self.home(a)
        # A waiting arm asks again every tick: its sweep is the same while it and its target stay put.
        q = self._joints(arm)
        key = (*target.T_base_tcp_ur, *(() if q is None else (round(float(v), 6) for v in q)))
        cached = self._swept.get(arm)
        mine = cached[1] if cached is not None and cached[0] == key else self.sweep(arm, target)
        self._swept[arm] = (key, mine)
        if mine is None:
            return None
        for other in sorted(self.robots):
            if other == arm:
                continue
            theirs = self._flight.get(other) or self.body(other)
            if theirs is not None and arm_body.clearance(mine, theirs)[0] < MARGIN_M:
                if self.waiting.get(arm) != other:
                    log.info("%s waits: its move would come within %.0f mm of %s", arm, MARGIN_M * 1000, other)
                self.waiting[arm] = other
                return other
        self.waiting.pop(arm, None)
        self._flight[arm] = mine
        return None

    def _move_ended(self, arm: str) -> bool:
        robot = self.robots[arm]
        try:
            return not robot.connected or robot.motion_done()
        except PlantorvError:  # a fault stops the arm where it is; its own leaf reports it
            return True

    def way_back(self, arm: str) -> bool:
        """Whether ``arm`` should first draw back to its tucked spot: it waits for an arm that waits for it,
        and is the later of the two in name order."""
        other = self.waiting.get(arm)
        return other is not None and self.waiting.get(other) == arm and arm > other

    def ended(self, arm: str) -> None:
        self._flight.pop(arm, None)
        self.waiting.pop(arm, None)
