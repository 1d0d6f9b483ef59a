"""Tool poses named by frame: ``T_base_tcp`` as a UR pose ``[x, y, z, rx, ry, rz]`` (rotation vector).

UR controllers take and report poses as position in metres plus an axis-angle rotation vector in
radians; keeping that form in the value type means what is printed is exactly what is sent.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import field_validator

from plantorv.model.base import Frozen
from plantorv.model.transform import Transform

UrPose = tuple[float, float, float, float, float, float]


def rotvec_to_matrix(rv: np.ndarray) -> np.ndarray:
    """Rodrigues: axis-angle vector (3,) → rotation matrix (3, 3)."""
    rv = np.asarray(rv, dtype=float).reshape(3)
    theta = float(np.linalg.norm(rv))
    if theta < 1e-12:
        return np.eye(3)
    k = rv / theta
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(theta) * kx + (1.0 - math.cos(theta)) * (kx @ kx)


def matrix_to_rotvec(r: np.ndarray) -> np.ndarray:
    """Rotation matrix → axis-angle vector, stable near 0 and π (where UR poses often sit: tool down)."""
    r = np.asarray(r, dtype=float)
    cos_t = max(-1.0, min(1.0, (float(np.trace(r)) - 1.0) / 2.0))
    theta = math.acos(cos_t)
    if theta < 1e-9:
        return np.zeros(3)
    if math.pi - theta < 1e-6:
        # Near π the antisymmetric part vanishes; take the axis from the symmetric part instead.
        b = (r + np.eye(3)) / 2.0
        i = int(np.argmax(np.diag(b)))
        axis = b[:, i] / math.sqrt(max(b[i, i], 1e-12))
        axis /= np.linalg.norm(axis)
        return axis * theta
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]]) / (2.0 * math.sin(theta))
    return w * theta


def top_down_rotation(yaw_rad: float) -> np.ndarray:
    """Tool z pointing straight down (−z of the base), tool x along ``yaw`` in the table plane."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rx_pi = np.diag([1.0, -1.0, -1.0])
    return rz @ rx_pi


class TcpPose(Frozen):
    """``T_base_tcp``: the tool centre point in the robot base frame, as the controller takes it."""

    T_base_tcp_ur: UrPose  # noqa: N815 - frame naming: [x, y, z, rx, ry, rz], metres and radians

    @field_validator("T_base_tcp_ur")
    @classmethod
    def _finite(cls, v: UrPose) -> UrPose:
        if not all(math.isfinite(x) for x in v):
            raise ValueError(f"pose has non-finite values: {list(v)}")
        return v

    @classmethod
    def from_transform(cls, t: Transform) -> TcpPose:
        rv = matrix_to_rotvec(t.R)
        p = t.t
        return cls(T_base_tcp_ur=(float(p[0]), float(p[1]), float(p[2]), float(rv[0]), float(rv[1]), float(rv[2])))

    @classmethod
    def top_down(cls, x: float, y: float, z: float, yaw_rad: float = 0.0) -> TcpPose:
        return cls.from_transform(Transform.from_rt(top_down_rotation(yaw_rad), np.array([x, y, z])))

    @property
    def position_m(self) -> np.ndarray:
        return np.array(self.T_base_tcp_ur[:3], dtype=float)

    @property
    def rotation(self) -> np.ndarray:
        return rotvec_to_matrix(np.array(self.T_base_tcp_ur[3:]))

    def transform(self) -> Transform:
        return Transform.from_rt(self.rotation, self.position_m)

    def with_z(self, z: float) -> TcpPose:
        x, y, _, rx, ry, rz = self.T_base_tcp_ur
        return TcpPose(T_base_tcp_ur=(x, y, z, rx, ry, rz))

    def ur(self) -> list[float]:
        """The list ur_rtde's ``moveL`` takes."""
        return [float(v) for v in self.T_base_tcp_ur]

    def __str__(self) -> str:
        x, y, z, rx, ry, rz = self.T_base_tcp_ur
        return f"[{x:+.4f}, {y:+.4f}, {z:+.4f} | {rx:+.3f}, {ry:+.3f}, {rz:+.3f}]"


StepKind = Literal["move", "grip", "release"]


class Waypoint(Frozen):
    """One step of a primitive: a straight tool move to ``pose``, or a gripper action at the current pose.

    ``name`` says which part of the fixed shape it is (rise, traverse, approach, descend, close, open,
    retreat) so a printed primitive can be read and compared with the plan.
    """

    name: str
    kind: StepKind
    pose: TcpPose | None = None
    width_m: float | None = None  # gripper opening for grip/release
    speed_scale: float = 1.0  # fraction of the primitive's speed (slow near objects)

    def describe(self) -> str:
        if self.kind == "move" and self.pose is not None:
            return f"{self.name:<10} moveL {self.pose} x{self.speed_scale:.2f}"
        width = f"{self.width_m * 1000:.1f} mm" if self.width_m is not None else "?"
        return f"{self.name:<10} {'close' if self.kind == 'grip' else 'open'} gripper to {width}"
