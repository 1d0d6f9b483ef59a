"""The speed model: action durations from metric positions, bounded to the paper's [2, 30] time units.

One time unit is one second. A move is an approach + retreat of the gripper (constant) plus the
Cartesian path from where the object is to where it goes at a cruise speed, like a UR3 moving
`moveL` at a careful 5 cm/s. A pick alone (pick/place domains) is the approach + grasp + retreat.
Positions that are unknown (no metric position) get the longest path, so plans stay conservative.
"""

from __future__ import annotations

import math

from plantorv.model.base import Vec3

MIN_DURATION = 2.0
MAX_DURATION = 30.0
APPROACH_RETREAT_S = 2.0  # down 10 cm and up 10 cm at ~0.1 m/s
GRASP_S = 0.5  # gripper close/open
CRUISE_SPEED_M_S = 0.05
UNKNOWN_PATH_M = (MAX_DURATION - APPROACH_RETREAT_S) * CRUISE_SPEED_M_S


def clamp(seconds: float) -> float:
    """Bound to [2, 30] and round to 0.1 s (engines print durations with few digits)."""
    return round(min(MAX_DURATION, max(MIN_DURATION, seconds)), 1)


def path_length(a: Vec3 | None, b: Vec3 | None) -> float:
    """Horizontal travel between two spots (the lift is part of approach/retreat)."""
    if a is None or b is None:
        return UNKNOWN_PATH_M
    return math.hypot(a[0] - b[0], a[1] - b[1])


def move_duration(a: Vec3 | None, b: Vec3 | None) -> float:
    """A whole move: approach, grasp, retreat, carry, approach, release, retreat."""
    return clamp(2 * APPROACH_RETREAT_S + 2 * GRASP_S + path_length(a, b) / CRUISE_SPEED_M_S)


def pick_duration() -> float:
    return clamp(APPROACH_RETREAT_S + GRASP_S)


def place_duration(a: Vec3 | None, b: Vec3 | None) -> float:
    """Carry the held object from its spot ``a`` to ``b`` and release it."""
    return clamp(APPROACH_RETREAT_S + GRASP_S + path_length(a, b) / CRUISE_SPEED_M_S)
