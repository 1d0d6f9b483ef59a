"""Where each arm of a plan stands: one base transform per arm, and one simulated robot per arm.

The plan's frame is the first arm's base frame (the scene's "base"); every other arm is placed by its
``Arm.base_position_m`` and turned to face the objects, which is how a second arm is mounted across
the table.
"""

from __future__ import annotations

import math

import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution.robot import Robot
from plantorv.execution.safety import SafetyLimits
from plantorv.model.plan import Plan
from plantorv.model.transform import Transform
from plantorv.sim.world import World


def plan_arms(plan: Plan) -> list[str]:
    """Arms the actions use, in first-use order (the state's first arm for actions without one)."""
    default = plan.state.arms[0].symbol if plan.state.arms else "arm1"
    return list(dict.fromkeys(a.arm or default for a in plan.actions)) or [default]


def arm_bases(plan: Plan) -> dict[str, Transform]:
    """``T_world_base`` per arm used by the plan."""
    known = {a.symbol: a for a in plan.state.arms}
    pts = [o.position_m for o in plan.state.objects if o.position_m is not None and o.frame == "base"]
    cx, cy = (float(np.mean([p[0] for p in pts])), float(np.mean([p[1] for p in pts]))) if pts else (0.3, 0.0)
    out: dict[str, Transform] = {}
    for i, name in enumerate(plan_arms(plan)):
        arm = known.get(name)
        if arm is None:
            if i == 0 and not known:
                out[name] = Transform.identity()
                continue
            raise ExecutionError(
                f"plan actions use arm {name!r}, which the plan's state does not describe (arms: "
                f"{', '.join(known) or 'none'}); its base position is unknown, re-plan with the arm in the state"
            )
        bx, by, bz = arm.base_position_m
        if i == 0 and (bx, by, bz) == (0.0, 0.0, 0.0):
            out[name] = Transform.identity()
            continue
        yaw = math.atan2(cy - by, cx - bx)
        c, s = math.cos(yaw), math.sin(yaw)
        out[name] = Transform.from_rt(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([bx, by, bz]))
    return out


def sim_robots(plan: Plan, world: World, limits: SafetyLimits | None = None) -> dict[str, Robot]:
    """One kinematic UR3 per arm of the plan, all acting on the same world, each stopping when its body
    touches another's."""
    from plantorv.execution.sim_robot import SimRobot

    bases = arm_bases(plan)
    bots = {arm: SimRobot(world, limits, T_world_base=None if t == Transform.identity() else t)
            for arm, t in bases.items()}
    for arm, bot in bots.items():
        bot.name_in_plan = arm
        bot.peers = tuple(b for a, b in bots.items() if a != arm)
    return {a: b for a, b in bots.items()}
