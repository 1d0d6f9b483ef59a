"""UR3 kinematics from the standard DH parameters: forward kinematics and a damped least-squares IK.

The simulated arm uses IK to reject poses the arm cannot reach (the safety box is a coarse filter;
the joint chain is the truth) and follows straight tool paths by solving it along them.
"""

from __future__ import annotations

import math

import numpy as np

from plantorv.execution.poses import matrix_to_rotvec
from plantorv.geometry.ur3 import UR3_A, UR3_ALPHA, UR3_D, dh, forward

__all__ = ["UR3_A", "UR3_ALPHA", "UR3_D", "UR3_HOME_Q", "forward", "inverse", "jacobian"]

# An elbow-up, tool-down configuration with the tool over +x (the table in front of the robot).
UR3_HOME_Q = (math.pi, -1.7, 1.7, -1.5708, -1.5708, 0.0)
_dh = dh


def _error(t: np.ndarray, target: np.ndarray) -> np.ndarray:
    dp = target[:3, 3] - t[:3, 3]
    dr = matrix_to_rotvec(target[:3, :3] @ t[:3, :3].T)
    return np.concatenate([dp, dr])


def jacobian(q: np.ndarray | tuple[float, ...], T_flange_tcp: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
    """(``T_base_tcp``, 6×6 geometric Jacobian [linear; angular] in the base frame) from one pass.

    Joint i turns about the z axis of DH frame i−1, so column i is (z × (p_tcp − o), z): the same
    matrix a numeric Jacobian of the pose error approximates, at a seventh of the cost.
    """
    t = np.eye(4)
    axes, origins = [], []
    for i in range(6):
        axes.append(t[:3, 2].copy())
        origins.append(t[:3, 3].copy())
        t = t @ _dh(float(q[i]), UR3_D[i], UR3_A[i], UR3_ALPHA[i])
    if T_flange_tcp is not None:
        t = t @ T_flange_tcp
    z, o = np.array(axes), np.array(origins)
    return t, np.vstack([np.cross(z, t[:3, 3] - o).T, z.T])


def inverse(
    target: np.ndarray,
    q0: np.ndarray | tuple[float, ...],
    T_flange_tcp: np.ndarray | None = None,  # noqa: N803
    *,
    tol_m: float = 1e-5,
    tol_rad: float = 1e-4,
    iterations: int = 200,
) -> np.ndarray | None:
    """Joint angles reaching the 4×4 ``target`` starting from ``q0``, or None when it is unreachable.

    Damped least squares on the geometric Jacobian: seeded from the current joints it converges to
    the nearby solution, which keeps consecutive moves in the same arm configuration.
    """
    q = np.array(q0, dtype=float)
    damping = 1e-3
    for _ in range(iterations):
        t, jac = jacobian(q, T_flange_tcp)
        e = _error(t, target)
        if np.linalg.norm(e[:3]) < tol_m and np.linalg.norm(e[3:]) < tol_rad:
            return np.asarray((q + np.pi) % (2 * np.pi) - np.pi)
        # e(q+dq) ≈ e − J dq with J = d(pose)/dq, so solve J dq = e.
        step = jac.T @ np.linalg.solve(jac @ jac.T + damping * np.eye(6), e)
        norm = float(np.linalg.norm(step))
        if norm > 0.5:
            step *= 0.5 / norm
        q = q + step
    return None
