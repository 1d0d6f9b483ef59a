"""The simulated robot: a kinematic UR3 with a 2F-85 acting on the synthetic :class:`World`.

A ``moveL`` is a straight line in Cartesian space, as on the real controller: position linear, tool
orientation by slerp, with a smooth start and stop. The UR3's inverse kinematics is solved along the
line when the move starts (every few millimetres, each solve seeded with the previous joints), so an
unreachable target, or a line that leaves the reachable space or crosses a singularity on the way,
is refused before anything moves; the joints are interpolated between those samples over a
simulated clock that :meth:`SimRobot.advance` moves forward, so a tree runs at full speed in tests. Closing the gripper grasps the top object under the fingers
only when the fingertips are inside its height band and it fits the stroke; otherwise the gripper
reports no object, as a real 2F-85 does.
"""

from __future__ import annotations

import math

import numpy as np

from plantorv.errors import RobotError, SafetyError, SimError
from plantorv.execution import kinematics
from plantorv.execution.motion import ROBOTIQ_2F85_TCP_OFFSET_M
from plantorv.execution.poses import TcpPose, matrix_to_rotvec, rotvec_to_matrix
from plantorv.execution.robot import (
    FINGER_PAD_HEIGHT_M,
    FINGER_PAD_WIDTH_M,
    FINGER_THICKNESS_M,
    GripperState,
    Robot,
)
from plantorv.execution.safety import SafetyLimits
from plantorv.geometry import arm_body
from plantorv.logs import get_logger
from plantorv.model.transform import Transform
from plantorv.sim.world import World

log = get_logger("execution")

JOINT_SPEED_RAD_S = 1.05  # ur_rtde's moveJ default: a conservative joint speed bound
GRIPPER_SPEED_M_S = 0.15  # 2F-85 at full speed
SLIP_REACH_M = (0.18, 0.38)  # where a slipped object may land, from the arm's base axis
# IK samples along a straight move: joint interpolation between samples this close stays well under a
# millimetre from the line (tests/execution/test_execution_cartesian.py measures it).
PATH_STEP_M = 0.01
PATH_STEP_RAD = math.radians(3.0)
# Joint change between two samples beyond which the line is taken to cross a singularity (a wrist or
# shoulder flip the real arm would fault on): normal samples change a joint by a few hundredths.
MAX_SAMPLE_JOINT_STEP_RAD = 0.5


def _yaw(rot: np.ndarray) -> float:
    return math.atan2(float(rot[1, 0]), float(rot[0, 0]))


class SimRobot(Robot):
    name = "sim"
    simulated = True

    def __init__(
        self,
        world: World | None = None,
        limits: SafetyLimits | None = None,
        *,
        tcp_offset_m: float = ROBOTIQ_2F85_TCP_OFFSET_M,
        home_q: tuple[float, ...] = kinematics.UR3_HOME_Q,
        T_world_base: Transform | None = None,  # noqa: N803
        slip_grasps: int = 0,
    ) -> None:
        super().__init__(limits, T_world_base)
        # Fault injection: the next ``slip_grasps`` grasps push the object aside instead of lifting it,
        # so the gripper closes on nothing and the object is no longer where the scene says it is.
        self.slip_grasps = max(0, int(slip_grasps))
        self.world = world if world is not None else World()
        self._tool = np.eye(4)
        self._tool[2, 3] = tcp_offset_m
        self._home_q = np.array(home_q, dtype=float)
        self._t = 0.0
        self._q = self._home_q.copy()
        self._seg: tuple[np.ndarray, float, float] | None = None  # joints along the line (n+1, 6), t0, t1
        self._width = 0.0  # starts closed: the fingers open above the first target (primitives.pick)
        self._grip: tuple[float, float, float, float] | None = None  # w0, w1, t0, t1
        self._grip_closing = False
        self._held: str | None = None
        self._held_yaw_offset = 0.0
        self._held_shift = 0.0
        self._fault: str | None = None
        self.name_in_plan = "arm"
        # The other arms on the same table (sim_robots sets them): a body touching one is a protective stop.
        self.peers: tuple[SimRobot, ...] = ()

    @classmethod
    def from_spec(cls, rest: str, *, world: World | None = None, limits: SafetyLimits | None = None) -> SimRobot:
        """``--robot sim``: acts on ``world`` (the scene's own simulator world)."""
        return cls(world, limits)

    @classmethod
    def check_available(cls) -> str | None:
        return None

    # -- lifecycle ----------------------------------------------------------------------------------
    def _connect(self) -> None:
        self._q = self._home_q.copy()

    def _close(self) -> None:
        self._seg = None

    # -- clock --------------------------------------------------------------------------------------
    def clock(self) -> float:
        return self._t

    def advance(self, dt: float) -> None:
        self._t += max(0.0, dt)
        self._integrate()

    def _integrate(self) -> None:
        if self._seg is not None:
            qs, t0, t1 = self._seg
            s = 1.0 if t1 <= t0 else min(1.0, (self._t - t0) / (t1 - t0))
            s = s * s * (3.0 - 2.0 * s)  # smooth start and stop
            u = s * (len(qs) - 1)
            k = min(int(u), len(qs) - 2)
            self._q = qs[k] + (u - k) * (qs[k + 1] - qs[k])
            if self._t >= t1:
                self._q, self._seg = qs[-1].copy(), None
            hit = self._finger_collision() or self._arm_collision()
            if hit is not None:
                # What a real arm does on contact: a protective stop where it is.
                self._seg, self._fault = None, hit
        if self._grip is not None:
            w0, w1, t0, t1 = self._grip
            s = 1.0 if t1 <= t0 else min(1.0, (self._t - t0) / (t1 - t0))
            self._width = w0 + s * (w1 - w0)
            if self._t >= t1:
                self._width, self._grip = w1, None
                self._finish_grip()

    # -- motion -------------------------------------------------------------------------------------
    def _joint_positions(self) -> tuple[float, ...] | None:
        return tuple(float(v) for v in self._q)

    def _tcp_matrix(self) -> np.ndarray:
        """T_base_tcp of the arm (its own base frame)."""
        return kinematics.forward(self._q, self._tool)

    def _world_tcp(self) -> np.ndarray:
        """T_world_tcp: where the fingers are in the world the objects live in."""
        m = self._tcp_matrix()
        return m if self.T_world_base is None else self.T_world_base.matrix() @ m

    def _tcp_pose(self) -> TcpPose:
        return TcpPose.from_transform(Transform.from_matrix(self._tcp_matrix()))

    def _move_l(self, pose: TcpPose, speed: float, accel: float) -> None:
        target = pose.transform().matrix()
        if kinematics.inverse(target, self._q, self._tool) is None:
            raise SafetyError(f"refused target {pose}: the UR3 has no inverse-kinematics solution there; nothing was sent")
        start = self._tcp_matrix()
        qs = self._line_joints(start, target, pose)
        dist = float(np.linalg.norm(target[:3, 3] - start[:3, 3]))
        t_cart = dist / speed + speed / accel if dist > 0 else 0.0
        # The slowest joint at the joint speed bound, over the path it really takes.
        t_joint = float(np.max(np.sum(np.abs(np.diff(qs, axis=0)), axis=0))) / JOINT_SPEED_RAD_S
        self._seg = (qs, self._t, self._t + max(t_cart, t_joint, 1e-3))

    def _line_joints(self, start: np.ndarray, target: np.ndarray, pose: TcpPose) -> np.ndarray:
        """Joints at evenly spaced samples of the straight line (position linear, orientation slerp
        R0·exp(s·log(R0ᵀR1))) from ``start`` to ``target``; refuses a line the arm cannot follow."""
        p0, p1 = start[:3, 3], target[:3, 3]
        r0 = start[:3, :3]
        w = matrix_to_rotvec(r0.T @ target[:3, :3])
        n = max(1, math.ceil(float(np.linalg.norm(p1 - p0)) / PATH_STEP_M), math.ceil(float(np.linalg.norm(w)) / PATH_STEP_RAD))
        qs = np.empty((n + 1, 6))
        qs[0] = q = self._q
        m = np.eye(4)
        for k in range(1, n + 1):
            s = k / n
            m[:3, :3], m[:3, 3] = r0 @ rotvec_to_matrix(s * w), p0 + s * (p1 - p0)
            sol = kinematics.inverse(m, q, self._tool, iterations=60)
            where = f"({m[0, 3]:.3f}, {m[1, 3]:.3f}, {m[2, 3]:.3f}), {s:.0%} of the way"
            if sol is None:
                raise SafetyError(f"refused target {pose}: the straight line there leaves the UR3's reachable space at {where}; nothing was sent")
            sol = q + (sol - q + math.pi) % (2 * math.pi) - math.pi  # each joint the short way from the last sample
            if float(np.max(np.abs(sol - q))) > MAX_SAMPLE_JOINT_STEP_RAD:
                raise SafetyError(f"refused target {pose}: the straight line there crosses a singularity of the UR3 at {where}; nothing was sent")
            qs[k] = q = sol
        return qs

    def _motion_done(self) -> bool:
        if self._fault is not None:
            raise RobotError(f"protective stop: {self._fault}")
        return self._seg is None

    def _finger_collision(self) -> str | None:
        """The object a fingertip has run into, if any (fingers either side of the TCP along tool y)."""
        m = self._world_tcp()
        z = float(m[2, 3])
        placed = self.world.placed
        if not placed or z >= max(o.top_z for o in placed):
            return None  # above everything: the common case while traversing
        ax, ay = m[:2, 0], m[:2, 1]
        # Sample each finger's footprint (pad face to outer face × pad width), not just its centre line.
        offsets = [(side * (self._width / 2 + f * FINGER_THICKNESS_M), along * FINGER_PAD_WIDTH_M / 2)
                   for side in (-1.0, 1.0) for f in (0.1, 0.5, 1.0) for along in (-1.0, 0.0, 1.0)]
        for across, along in offsets:
            x, y = (m[:2, 3] + across * ay + along * ax).tolist()
            for obj in placed:
                fp = obj.footprint()
                if not fp.contains_point(x, y):
                    continue
                floor = obj.surface_z if obj.kind == "tray" and fp.shrunk(obj.wall_m).contains_point(x, y) else obj.top_z
                if obj.z - 1e-6 <= z < floor - 1e-3:
                    return f"a finger hit {obj.id!r} at ({x:.3f}, {y:.3f}, {z:.3f})"
        return None

    def body(self) -> list[arm_body.Capsule]:
        """The arm and gripper as capsules in the world frame, where they are now."""
        base = np.eye(4) if self.T_world_base is None else self.T_world_base.matrix()
        return arm_body.arm_capsules(self._q, base, float(self._tool[2, 3]))

    def _arm_collision(self) -> str | None:
        """The other arm this one's body has run into, if any."""
        if not self.peers:
            return None
        mine = self.body()
        for peer in self.peers:
            gap, i, j = arm_body.clearance(mine, peer.body())
            if gap < 0.0:
                return (f"its {arm_body.PART_NAMES[i]} hit {peer.name_in_plan}'s {arm_body.PART_NAMES[j]} "
                        f"(overlap {-gap * 1000:.0f} mm)")
        return None

    def _stop(self) -> None:
        self._seg = None  # the kinematic arm stops where it is
        self._grip = None

    # -- gripper ------------------------------------------------------------------------------------
    def _gripper_move(self, width_m: float, speed: float, force: float) -> None:
        self._grip_closing = width_m < self._width
        if not self._grip_closing and self._held is not None:
            self._release()
        target = width_m
        if self._grip_closing:
            target = self._contact_width(width_m)
        dt = abs(target - self._width) / (GRIPPER_SPEED_M_S * max(speed, 0.05))
        self._grip = (self._width, target, self._t, self._t + max(dt, 1e-3))

    def _finger_object(self) -> tuple[str, float] | None:
        """(id, width across the fingers) of the object the closing fingers would meet, or None."""
        m = self._world_tcp()
        x, y, z = (float(v) for v in m[:3, 3])
        obj = self.world.top_object_at(x, y)
        if obj is None or obj.kind == "tray":
            return None
        if not (obj.z - 1e-3 <= z <= obj.top_z - 1e-3 and z + FINGER_PAD_HEIGHT_M > obj.z):
            return None
        # Fingers close along the tool y axis: the object's extent in that direction.
        rel = _yaw(m[:3, :3]) - obj.yaw
        sx, sy = obj.size_m[0], obj.size_m[1]
        across = sx if obj.shape == "cylinder" else abs(math.sin(rel)) * sx + abs(math.cos(rel)) * sy
        return obj.id, float(across)

    def _contact_width(self, width_m: float) -> float:
        hit = self._finger_object()
        if hit is None or hit[1] > self._width + 1e-6:
            return width_m  # nothing between the fingers (or it does not fit): close fully
        return max(width_m, hit[1])

    def _finish_grip(self) -> None:
        if not self._grip_closing:
            return
        hit = self._finger_object()
        if hit is None or abs(hit[1] - self._width) > 2e-3:
            return
        if self.slip_grasps > 0 and self._slip(hit[0]):
            self.slip_grasps -= 1
            self._width = 0.0  # nothing left between the fingers: they close fully
            return
        try:
            self.world.hold(hit[0])
        except SimError as exc:
            log.info("sim gripper could not lift %s: %s", hit[0], exc)
            return
        self._held = hit[0]
        m = self._world_tcp()
        o = self.world.get(hit[0])
        self._held_yaw_offset = o.yaw - _yaw(m[:3, :3])
        # Closing centres the object between the fingers (tool y); along the pads (tool x) it stays where
        # the fingers met it.
        self._held_shift = float((o.x - m[0, 3]) * m[0, 0] + (o.y - m[1, 3]) * m[1, 0])

    def _slip(self, oid: str) -> bool:
        """The object squirts out of the closing fingers and lands a few centimetres away."""
        o = self.world.get(oid)
        for k in range(12):
            ang = o.yaw + k * math.pi / 6.0
            for dist in (0.05, 0.07, 0.09):
                x, y = o.x + dist * math.cos(ang), o.y + dist * math.sin(ang)
                # It lands where the arm can still reach it (the fault tests recovery, not the workspace).
                bx, by = (0.0, 0.0) if self.T_world_base is None else self.T_world_base.translation_m[:2]
                if not SLIP_REACH_M[0] <= math.hypot(x - bx, y - by) <= SLIP_REACH_M[1]:
                    continue
                below = self.world.top_object_at(x, y)
                if below is not None and below.id != oid and below.kind != "tray":
                    continue  # it falls to the table or a tray's floor, not to rest on another object's top
                try:
                    self.world.move(oid, x, y, o.yaw + 0.3)
                except SimError:
                    continue
                log.info("sim fault: grasp of %s slipped; it now lies at (%.3f, %.3f)", oid, x, y)
                return True
        return False

    def _release(self) -> None:
        assert self._held is not None
        m = self._world_tcp()
        oid, self._held = self._held, None
        x, y = float(m[0, 3] + self._held_shift * m[0, 0]), float(m[1, 3] + self._held_shift * m[1, 0])
        yaw = _yaw(m[:3, :3]) + self._held_yaw_offset
        try:
            self.world.place(oid, x, y, yaw)
        except SimError as exc:
            # Open fingers hold nothing: the object tips off what it hit and lands close by.
            landed = self._fall(oid, x, y, yaw)
            where = "" if landed is None else f"; it fell to ({landed[0]:.3f}, {landed[1]:.3f})"
            raise RobotError(f"released {oid!r} at ({m[0, 3]:.3f}, {m[1, 3]:.3f}) but it cannot rest there: {exc}{where}") from exc

    def _fall(self, oid: str, x: float, y: float, yaw: float) -> tuple[float, float] | None:
        """Where a dropped object comes to rest: the nearest spot around (x, y) it can settle on."""
        for dist in np.arange(0.01, 0.151, 0.01):
            for k in range(16):
                ang = k * math.pi / 8.0
                px, py = x + float(dist) * math.cos(ang), y + float(dist) * math.sin(ang)
                try:
                    self.world.place(oid, px, py, yaw + 0.2)
                except SimError:
                    continue
                log.info("sim: %s fell to (%.3f, %.3f)", oid, px, py)
                return px, py
        self._held = oid  # nowhere to land within reach of the fall: it stays between the fingers
        return None

    def _gripper_state(self) -> GripperState:
        return GripperState(moving=self._grip is not None, object_detected=self._held is not None, width_m=self._width)

    @property
    def holding(self) -> str | None:
        return self._held
