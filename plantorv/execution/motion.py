"""The motion primitives' settings: heights, depths, speeds and the arm they are for.

Its own module so that the traverse planner and the primitives, which both read it, need not import
each other.
"""

from __future__ import annotations

import numpy as np

from plantorv.execution.safety import SafetyLimits
from plantorv.geometry.placing import FINGER_DEPTH_M, TRAY_DROP_M
from plantorv.model.base import Frozen
from plantorv.model.transform import Transform

# Robotiq 2F-85 with its coupling: flange → fingertip centre along tool z.
ROBOTIQ_2F85_TCP_OFFSET_M = 0.174


class MotionConfig(Frozen):
    transit_z_m: float = 0.16  # height of every traverse (a UR3 with a 2F-85 reaches 0.45 m out at this height)
    # Within this radius it reaches 0.27 m high (0.39 m out at 0.25 m, 0.31 m at 0.30 m, top-down): objects
    # put aside on the table go here first, so lifting them onto a tower later stays within reach.
    stack_reach_m: float = 0.36
    approach_m: float = 0.08  # start of the straight vertical part above the target
    finger_depth_m: float = FINGER_DEPTH_M  # how far below an object's top the fingertips close
    place_gap_m: float = 0.004  # release this far above the support (blocks, table)
    tray_drop_m: float = TRAY_DROP_M  # release this far above a tray floor (knowledge's room(T) assumes it)
    descend_speed_scale: float = 0.3
    tcp_offset_m: float = ROBOTIQ_2F85_TCP_OFFSET_M
    reach_m: tuple[float, float] = (0.16, 0.46)  # where free table spots are searched
    # The arm's shoulder axis in the plan frame and the safety layer's inner radius around it, which
    # traverses go round (see for_arm: a second arm stands elsewhere).
    shoulder_xy_m: tuple[float, float] = SafetyLimits().shoulder_xy_m
    reach_min_m: float = SafetyLimits().reach_min_m


def for_arm(cfg: MotionConfig, limits: SafetyLimits, T_world_base: Transform | None = None) -> MotionConfig:  # noqa: N803
    """``cfg`` with the shoulder and inner radius of the arm whose limits and base these are."""
    sx, sy = limits.shoulder_xy_m
    if T_world_base is not None:
        sx, sy = (float(v) for v in T_world_base.apply(np.array([sx, sy, 0.0]))[:2])
    if (sx, sy) == cfg.shoulder_xy_m and limits.reach_min_m == cfg.reach_min_m:
        return cfg
    return cfg.model_copy(update={"shoulder_xy_m": (sx, sy), "reach_min_m": limits.reach_min_m})
