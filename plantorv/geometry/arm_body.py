"""A UR3 with its gripper as a chain of capsules, and how close two such arms come.

Two arms over one table can hit each other away from any object: while both traverse above the table,
or when one reaches under the other. The capsules follow the joint origins of the published DH chain
(:func:`plantorv.geometry.ur3.joint_frames`) with radii a little over the UR3's link tubes (upper arm
and forearm ~75 and ~63 mm across, wrists 63 mm) and the Robotiq 2F-85's body, so a clearance above
zero means the bodies do not touch.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from plantorv.geometry.ur3 import joint_frames

# Radius of each capsule from joint origin i to i + 1 (0: the base column, 5: the last wrist), then the gripper.
LINK_RADII_M = (0.065, 0.045, 0.040, 0.035, 0.035, 0.035)
GRIPPER_RADIUS_M = 0.045

Capsule = tuple[np.ndarray, np.ndarray, float]  # end, end, radius (world frame)


def arm_capsules(q: np.ndarray | tuple[float, ...], T_world_base: np.ndarray, tcp_offset_m: float) -> list[Capsule]:  # noqa: N803
    """The arm at joint angles ``q`` (its base at ``T_world_base``) as capsules in the world frame, the
    gripper from the flange to the TCP last."""
    frames = [T_world_base @ f for f in joint_frames(q)]
    pts = [f[:3, 3] for f in frames]
    caps: list[Capsule] = [(pts[i], pts[i + 1], LINK_RADII_M[i]) for i in range(6)]
    tcp = frames[-1][:3, 3] + frames[-1][:3, 2] * tcp_offset_m
    caps.append((pts[-1], tcp, GRIPPER_RADIUS_M))
    return caps


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Shortest distance between segments p1–q1 and p2–q2 (Ericson, Real-Time Collision Detection 5.1.9)."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e, f = float(d1 @ d1), float(d2 @ d2), float(d2 @ r)
    eps = 1e-12
    if a <= eps and e <= eps:
        return float(np.linalg.norm(r))
    if a <= eps:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = float(d1 @ r)
        if e <= eps:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = float(d1 @ d2)
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    return float(np.linalg.norm((p1 + d1 * s) - (p2 + d2 * t)))


def clearance(a: Sequence[Capsule], b: Sequence[Capsule]) -> tuple[float, int, int]:
    """The smallest gap between the surfaces of two capsule chains (negative: they overlap), and the
    indices of the two capsules that make it."""
    best = (float("inf"), -1, -1)
    for i, (p1, q1, r1) in enumerate(a):
        for j, (p2, q2, r2) in enumerate(b):
            gap = segment_distance(p1, q1, p2, q2) - r1 - r2
            if gap < best[0]:
                best = (gap, i, j)
    return best


PART_NAMES = ("base", "upper arm", "forearm", "wrist 1", "wrist 2", "wrist 3", "gripper")  # by capsule index
