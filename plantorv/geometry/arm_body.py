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


def segment_distances(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Shortest distance between segments p1[k]–q1[k] and p2[k]–q2[k] for every row k ((n, 3) arrays),
    after Ericson, Real-Time Collision Detection 5.1.9, batched."""
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a, e = np.einsum("ij,ij->i", d1, d1), np.einsum("ij,ij->i", d2, d2)
    b, c, f = np.einsum("ij,ij->i", d1, d2), np.einsum("ij,ij->i", d1, r), np.einsum("ij,ij->i", d2, r)
    eps = 1e-12
    a_ok, e_ok = a > eps, e > eps
    a_s, e_s = np.where(a_ok, a, 1.0), np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1.0), 0.0, 1.0), 0.0)
    t = (b * s + f) / e_s
    low, high = t < 0.0, t > 1.0
    s = np.where(low, np.clip(-c / a_s, 0.0, 1.0), np.where(high, np.clip((b - c) / a_s, 0.0, 1.0), s))
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments (points)
    s = np.where(~a_ok, 0.0, np.where(~e_ok, np.clip(-c / a_s, 0.0, 1.0), s))
    t = np.where(~e_ok, 0.0, np.where(~a_ok, np.clip(f / e_s, 0.0, 1.0), t))
    diff = (p1 + d1 * s[:, None]) - (p2 + d2 * t[:, None])
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def clearance(a: Sequence[Capsule], b: Sequence[Capsule]) -> tuple[float, int, int]:
    """The smallest gap between the surfaces of two capsule chains (negative: they overlap), and the
    indices of the two capsules that make it."""
    if not a or not b:
        return float("inf"), -1, -1
    pa, qa, ra = (np.array([c[k] for c in a], dtype=float) for k in range(3))
    pb, qb, rb = (np.array([c[k] for c in b], dtype=float) for k in range(3))
    n, m = len(a), len(b)
    ii, jj = np.repeat(np.arange(n), m), np.tile(np.arange(m), n)
    gaps = segment_distances(pa[ii], qa[ii], pb[jj], qb[jj]) - ra[ii] - rb[jj]
    k = int(np.argmin(gaps))
    return float(gaps[k]), int(ii[k]), int(jj[k])


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> float:
    """Shortest distance between segments p1–q1 and p2–q2."""
    return float(segment_distances(*(np.asarray(v, dtype=float)[None] for v in (p1, q1, p2, q2)))[0])


PART_NAMES = ("base", "upper arm", "forearm", "wrist 1", "wrist 2", "wrist 3", "gripper")  # by capsule index
