"""The robot interface: public methods validate (safety layer), protected ``_`` methods implement.

Every command is non-blocking: :meth:`Robot.move_l` and :meth:`Robot.gripper_move` start work and the
behaviour tree polls :meth:`Robot.motion_done` / :meth:`Robot.gripper_state` on later ticks. Backends
override only the protected methods, so none can skip :class:`SafetyLimits`.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

from plantorv.backend import Backend
from plantorv.errors import RobotError, RobotNotConnectedError, SafetyError
from plantorv.execution.poses import TcpPose
from plantorv.execution.safety import SafetyLimits
from plantorv.geometry.placing import (  # noqa: F401  (2F-85 geometry, shared with knowledge; re-exported)
    FINGER_PAD_HEIGHT_M,
    FINGER_PAD_WIDTH_M,
    FINGER_THICKNESS_M,
    GRIPPER_MAX_WIDTH_M,
)
from plantorv.logs import get_logger
from plantorv.model.transform import Transform

log = get_logger("execution")



@dataclass(frozen=True, slots=True)
class GripperState:
    """What the gripper reports: still moving, an object between the fingers, its opening, a fault."""

    moving: bool
    object_detected: bool
    width_m: float
    fault: str | None = None


class Robot(Backend, ABC):
    """One arm with a parallel gripper. Construct, then :meth:`setup` (connects); :meth:`close` in
    ``finally``, or ``with robot:`` (which also stops the arm when the block raises)."""

    name = "robot"
    simulated = False  # True when clock()/advance() are simulated time (sim, mock)

    def __init__(self, limits: SafetyLimits | None = None, T_world_base: Transform | None = None) -> None:  # noqa: N803
        self.limits = limits or SafetyLimits()
        # Poses in and out of the public methods are in the plan's frame (the first arm's base); a
        # second arm standing elsewhere converts them to its own base frame, where its limits apply.
        self.T_world_base = T_world_base
        super().__init__()
        self.commands: list[str] = []  # every command that reached the backend, in order
        self._connected = False

    # -- lifecycle ----------------------------------------------------------------------------------
    def setup(self) -> None:
        """Connect (the backend's ``_connect``); once."""
        if not self._connected:
            self._connect()
            self._connected = True

    def close(self) -> None:
        if self._connected:
            self._connected = False
            self._close()

    def __enter__(self) -> Robot:
        self.setup()
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            if exc[0] is not None:
                self.stop()
        finally:
            self.close()

    @property
    def connected(self) -> bool:
        return self._connected

    def _require(self) -> None:
        if not self._connected:
            raise RobotNotConnectedError(f"{self.name}: call setup() before sending commands")

    # -- public, validated commands -------------------------------------------------------------------
    def move_l(self, pose: TcpPose, speed: float, accel: float) -> None:
        """Start a straight tool move to ``pose`` (returns at once; poll :meth:`motion_done`)."""
        self._require()
        local = self.to_base(pose)
        self.limits.check_pose(local)
        # The line starts where the arm is now (a moveL sent mid-motion, too): ask the backend.
        self.limits.check_path(self._tcp_pose(), local)
        s, a = self.limits.clamp_speed(speed, accel)
        self.commands.append(f"moveL {local} v={s:.3f} a={a:.3f}")
        self._move_l(local, s, a)

    def gripper_move(self, width_m: float, speed: float = 1.0, force: float = 0.5) -> None:
        """Start opening/closing to ``width_m`` (0 = closed); speed and force are fractions 0–1."""
        self._require()
        if not 0.0 <= width_m <= GRIPPER_MAX_WIDTH_M + 1e-9:
            raise SafetyError(f"refused gripper width {width_m * 1000:.1f} mm: outside 0–{GRIPPER_MAX_WIDTH_M * 1000:.0f} mm")
        speed, force = min(max(speed, 0.0), 1.0), min(max(force, 0.0), 1.0)
        self.commands.append(f"gripper {width_m * 1000:.1f} mm speed={speed:.2f} force={force:.2f}")
        self._gripper_move(width_m, speed, force)

    def stop(self) -> None:
        """Decelerate any motion to a halt. Safe to call at any time, also when not connected."""
        if self._connected:
            self.commands.append("stop")
            try:
                self._stop()
            except RobotError as exc:  # a stop must not mask the error that caused it
                log.error("%s: stop failed: %s", self.name, exc)

    def motion_done(self) -> bool:
        """True when the last move finished; raises :class:`RobotError` on a fault or lost connection."""
        self._require()
        return self._motion_done()

    def gripper_state(self) -> GripperState:
        self._require()
        return self._gripper_state()

    def joint_positions(self) -> tuple[float, ...] | None:
        """The arm's joint angles (radians, base to wrist 3), or None when the backend does not know them;
        perception keeps the arm's links out of the objects it sees with them."""
        self._require()
        return self._joint_positions()

    def tcp_pose(self) -> TcpPose:
        """The tool pose in the plan's frame."""
        self._require()
        local = self._tcp_pose()
        return local if self.T_world_base is None else TcpPose.from_transform(self.T_world_base @ local.transform())

    def to_base(self, pose: TcpPose) -> TcpPose:
        """A plan-frame pose in this robot's own base frame."""
        return pose if self.T_world_base is None else TcpPose.from_transform(self.T_world_base.inverse() @ pose.transform())

    # -- time ---------------------------------------------------------------------------------------
    def clock(self) -> float:
        """Seconds on the robot's clock (simulated for the sim and the mock)."""
        return time.monotonic()

    def advance(self, dt: float) -> None:
        """Let ``dt`` seconds pass between two ticks (a real robot moves on its own: just wait)."""
        time.sleep(dt)

    # -- backend ------------------------------------------------------------------------------------
    @abstractmethod
    def _connect(self) -> None: ...

    @abstractmethod
    def _close(self) -> None: ...

    @abstractmethod
    def _move_l(self, pose: TcpPose, speed: float, accel: float) -> None: ...

    @abstractmethod
    def _gripper_move(self, width_m: float, speed: float, force: float) -> None: ...

    @abstractmethod
    def _stop(self) -> None: ...

    @abstractmethod
    def _motion_done(self) -> bool: ...

    @abstractmethod
    def _gripper_state(self) -> GripperState: ...

    @abstractmethod
    def _tcp_pose(self) -> TcpPose: ...

    def _joint_positions(self) -> tuple[float, ...] | None:
        return None
