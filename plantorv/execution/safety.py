"""The one safety layer every robot backend goes through: workspace box, floor, reach annulus, speeds.

:class:`plantorv.execution.robot.Robot` calls :meth:`SafetyLimits.check_pose`, :meth:`check_path` and
:meth:`clamp_speed` in its public methods before the backend's protected implementation runs, so a
target outside the limits never reaches a controller, whichever backend is used. A ``moveL`` is a
straight line, so its path is checked too: the box, the floor and the outer reach are convex (valid
endpoints keep the line inside), but a line between two valid points can cut the inner reach circle
around the shoulder axis, where the real arm meets a singularity or its own base.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import model_validator

from plantorv.errors import SafetyError
from plantorv.execution.poses import TcpPose
from plantorv.logs import get_logger
from plantorv.model.base import Frozen, Vec3

log = get_logger("execution")


class SafetyLimits(Frozen):
    """Limits in the robot base frame (z up, table at z = 0).

    The defaults suit a UR3 on the table: its nominal reach is 0.50 m, and close to the shoulder axis
    the wrist folds into itself, hence the inner radius.
    """

    workspace_min_m: Vec3 = (-0.55, -0.55, 0.0)
    workspace_max_m: Vec3 = (0.55, 0.55, 0.60)
    floor_z_m: float = 0.005  # lowest TCP height: the fingertips never touch the table
    reach_min_m: float = 0.12  # horizontal distance of the TCP from the shoulder axis
    reach_max_m: float = 0.50
    shoulder_xy_m: tuple[float, float] = (0.0, 0.0)
    max_speed_m_s: float = 0.25
    max_accel_m_s2: float = 1.2
    tool_down_tolerance_deg: float = 30.0  # how far from straight down the tool may point

    @model_validator(mode="after")
    def _ordered(self) -> SafetyLimits:
        if any(lo >= hi for lo, hi in zip(self.workspace_min_m, self.workspace_max_m, strict=True)):
            raise ValueError("workspace_min_m must be below workspace_max_m on every axis")
        if not 0 <= self.reach_min_m < self.reach_max_m:
            raise ValueError("need 0 <= reach_min_m < reach_max_m")
        if self.max_speed_m_s <= 0 or self.max_accel_m_s2 <= 0:
            raise ValueError("speed and acceleration limits must be positive")
        return self

    def violation(self, pose: TcpPose) -> str | None:
        """Why ``pose`` is refused, or None when it is inside every limit."""
        x, y, z = (float(v) for v in pose.position_m)
        lo, hi = self.workspace_min_m, self.workspace_max_m
        for axis, value, a, b in zip("xyz", (x, y, z), lo, hi, strict=True):
            if not a <= value <= b:
                return f"{axis} = {value:.3f} m is outside the workspace box [{a:.3f}, {b:.3f}] m"
        if z < self.floor_z_m:
            return f"z = {z:.3f} m is below the floor limit {self.floor_z_m:.3f} m"
        r = math.hypot(x - self.shoulder_xy_m[0], y - self.shoulder_xy_m[1])
        if r < self.reach_min_m:
            return f"{r:.3f} m from the shoulder axis is inside the minimum reach {self.reach_min_m:.3f} m"
        if r > self.reach_max_m:
            return f"{r:.3f} m from the shoulder axis is beyond the reach {self.reach_max_m:.3f} m"
        tool_z = pose.rotation[:, 2]
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, -float(tool_z[2])))))
        if tilt > self.tool_down_tolerance_deg:
            return f"tool tilted {tilt:.1f} deg from straight down (limit {self.tool_down_tolerance_deg:.1f} deg)"
        return None

    def path_violation(self, start: TcpPose, target: TcpPose) -> str | None:
        """Why the straight line from ``start`` (where the arm is) to ``target`` is refused, or None.

        Only the inner reach circle can be violated between valid endpoints (the endpoints themselves
        are :meth:`violation`'s job). A line whose closest approach is its start moves away from the
        axis and is allowed, so an arm that already stands too close can always back out.
        """
        p0, p1 = start.position_m, target.position_m
        c = np.array(self.shoulder_xy_m, dtype=float)
        d = p1[:2] - p0[:2]
        dd = float(d @ d)
        t = 0.0 if dd < 1e-12 else min(1.0, max(0.0, float((c - p0[:2]) @ d) / dd))
        if t <= 0.0:
            return None
        x, y, z = (float(v) for v in p0 + t * (p1 - p0))
        r = math.hypot(x - c[0], y - c[1])
        if r < self.reach_min_m:
            return (f"the straight line passes {r:.3f} m from the shoulder axis at ({x:.3f}, {y:.3f}, {z:.3f}), "
                    f"inside the minimum reach {self.reach_min_m:.3f} m")
        return None

    def check_path(self, start: TcpPose, target: TcpPose) -> None:
        reason = self.path_violation(start, target)
        if reason is not None:
            raise SafetyError(f"refused moveL from {start} to {target}: {reason}; nothing was sent to the robot")

    def check_pose(self, pose: TcpPose, what: str = "target") -> None:
        reason = self.violation(pose)
        if reason is not None:
            raise SafetyError(f"refused {what} {pose}: {reason}; nothing was sent to the robot")

    def clamp_speed(self, speed: float, accel: float) -> tuple[float, float]:
        """Clamp to the limits (with a log line when clamped); non-positive values are refused."""
        if not (math.isfinite(speed) and speed > 0 and math.isfinite(accel) and accel > 0):
            raise SafetyError(f"refused speed {speed} m/s / acceleration {accel} m/s^2: must be positive and finite")
        s, a = min(speed, self.max_speed_m_s), min(accel, self.max_accel_m_s2)
        if s < speed or a < accel:
            log.info("clamped speed %.3f→%.3f m/s, acceleration %.3f→%.3f m/s^2", speed, s, accel, a)
        return s, a
