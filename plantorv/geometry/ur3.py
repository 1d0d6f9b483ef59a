"""The UR3's joint chain: Universal Robots' published DH parameters and the frames they give.

Execution solves poses with it (:mod:`plantorv.execution.kinematics`); perception uses the joint origins
to keep the arm's own links out of the objects it sees (:mod:`plantorv.perception.keepout`).
"""

from __future__ import annotations

import math

import numpy as np

# Universal Robots' published DH parameters for the UR3 (metres, radians).
UR3_D = (0.1519, 0.0, 0.0, 0.11235, 0.08535, 0.0819)
UR3_A = (0.0, -0.24365, -0.21325, 0.0, 0.0, 0.0)
UR3_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)


def dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """The 4×4 transform of one DH link."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]]
    )


def joint_frames(q: np.ndarray | tuple[float, ...]) -> list[np.ndarray]:
    """``T_base_i`` for i = 0 (the base) … 6 (the flange) at joint angles ``q``."""
    if len(q) != 6:
        raise ValueError(f"a UR3 has 6 joints, got {len(q)} angles")
    t = np.eye(4)
    out = [t]
    for i in range(6):
        t = t @ dh(float(q[i]), UR3_D[i], UR3_A[i], UR3_ALPHA[i])
        out.append(t)
    return out


def forward(q: np.ndarray | tuple[float, ...], T_flange_tcp: np.ndarray | None = None) -> np.ndarray:  # noqa: N803
    """4×4 ``T_base_flange`` (or ``T_base_tcp`` when the tool offset is given) for joint angles ``q``."""
    t = joint_frames(q)[-1]
    return t @ T_flange_tcp if T_flange_tcp is not None else t
