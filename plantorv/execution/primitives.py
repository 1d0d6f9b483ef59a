"""Motion primitives with one fixed, inspectable shape.

pick:  rise (to transit height) → [via] → traverse → open → approach (straight down to approach height)
       → descend (slow) → close → retreat (straight up)
place: rise → [via] → traverse → approach → descend (slow) → open → retreat

Every move is a straight line (ur_rtde's moveL) and keeps the tool pointing straight down. Which way a
traverse goes (round the shoulder axis, round something tall) and how high is
:mod:`plantorv.execution.traverse`'s; "via" waypoints at transit height mark its corners. ``describe``
prints the waypoint list, which is what a dry run shows and what the robot receives.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution import placement
from plantorv.execution.motion import MotionConfig
from plantorv.execution.poses import TcpPose, Waypoint
from plantorv.execution.targets import Belief
from plantorv.execution.traverse import grasp_depth as _grasp_depth
from plantorv.execution.traverse import plan_traverse
from plantorv.geometry.placing import along_tool_x
from plantorv.model.plan import MotionStep


@dataclass(frozen=True, slots=True)
class PlaceTarget:
    """Where a held object goes: footprint centre, the height its bottom will rest at, its yaw there."""

    x: float
    y: float
    bottom_z: float
    description: str
    yaw: float = 0.0


@dataclass(frozen=True, slots=True)
class Primitive:
    kind: str  # pick | place
    object: str
    target: str | None
    waypoints: tuple[Waypoint, ...]
    place: PlaceTarget | None = None
    yaw_rad: float = 0.0

    def describe(self) -> str:
        head = f"{self.kind} {self.object}" + (f" -> {self.target}" if self.target else "")
        if self.place is not None:
            head += f"  ({self.place.description})"
        return "\n".join([head, *("  " + w.describe() for w in self.waypoints)])

    @property
    def end_pose(self) -> TcpPose:
        poses = [w.pose for w in self.waypoints if w.pose is not None]
        return poses[-1]


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


MIN_APPROACH_M = 0.03  # the shortest straight vertical part above a target (a high stack's top)


def _approach(sx: float, sy: float, start_yaw: float, x: float, y: float, z: float, yaw: float, cfg: MotionConfig,
              clear_z: float) -> float:
    """The approach height above the target: ``cfg.approach_m``, lowered in 1 cm steps (to
    :data:`MIN_APPROACH_M`) while the UR3 cannot take the transit or approach pose it implies — a place on
    a tall tower whose usual 8 cm approach would lift the wrist out of reach. Targets within the
    transit height keep the usual approach."""
    if z + cfg.approach_m + 0.02 <= max(cfg.transit_z_m, clear_z):
        return cfg.approach_m
    from plantorv.execution import kinematics

    tool = tool_transform(cfg)
    q0 = np.array(kinematics.UR3_HOME_Q)

    def ok(a: float) -> bool:
        transit = max(cfg.transit_z_m, z + a + 0.02, clear_z)
        poses = (TcpPose.top_down(sx, sy, transit, start_yaw), TcpPose.top_down(x, y, transit, yaw),
                 TcpPose.top_down(x, y, z + a, yaw))
        return all(kinematics.inverse(p.transform().matrix(), q0, tool) is not None for p in poses)

    a = cfg.approach_m
    while a > MIN_APPROACH_M + 1e-9 and not ok(a):
        a = round(a - 0.01, 3)
    return a


def _shape(start: TcpPose, x: float, y: float, z: float, yaw: float, cfg: MotionConfig, action: Waypoint,
           clear_z: float = 0.0, vias: list[tuple[float, float]] | None = None) -> list[Waypoint]:
    sx, sy = float(start.position_m[0]), float(start.position_m[1])
    start_yaw = _yaw_of(start)
    approach = _approach(sx, sy, start_yaw, x, y, z, yaw, cfg, clear_z)
    transit = max(cfg.transit_z_m, z + approach + 0.02, clear_z)
    above = TcpPose.top_down(x, y, z + approach, yaw)
    pts = [(sx, sy), *(vias or []), (x, y)]
    legs = [math.dist(p, q) for p, q in zip(pts, pts[1:], strict=False)]
    total = sum(legs) or 1.0
    turn = _wrap(yaw - start_yaw)
    via_wps = [Waypoint(name="via", kind="move", pose=TcpPose.top_down(vx, vy, transit, start_yaw + turn * sum(legs[:k + 1]) / total))
               for k, (vx, vy) in enumerate(vias or [])]
    return [
        Waypoint(name="rise", kind="move", pose=TcpPose.top_down(sx, sy, transit, start_yaw)),
        *via_wps,
        Waypoint(name="traverse", kind="move", pose=TcpPose.top_down(x, y, transit, yaw)),
        Waypoint(name="approach", kind="move", pose=above),
        Waypoint(name="descend", kind="move", pose=TcpPose.top_down(x, y, z, yaw), speed_scale=cfg.descend_speed_scale),
        action,
        Waypoint(name="retreat", kind="move", pose=above),
    ]


def _xy(pose: TcpPose) -> tuple[float, float]:
    return float(pose.position_m[0]), float(pose.position_m[1])


def _yaw_of(pose: TcpPose) -> float:
    x_axis = pose.rotation[:, 0]
    return math.atan2(float(x_axis[1]), float(x_axis[0]))


def pick(belief: Belief, step: MotionStep, start: TcpPose, cfg: MotionConfig) -> Primitive:
    obj = belief.pose_of(step.object)
    z = obj.top_m[2] - _grasp_depth(obj, cfg)
    grasp = placement.choose_grasp(belief, step.object, z)
    if grasp.tip_z is not None:  # shallow: over a rim or a neighbour that leaves no room lower down
        z = grasp.tip_z
        belief.grasp_depths[obj.scene_id] = obj.top_m[2] - z
    else:
        belief.grasp_depths.pop(obj.scene_id, None)
    tcp = along_tool_x(*obj.xy, grasp.yaw, grasp.shift_m)
    pts, clear_z = plan_traverse(belief, _xy(start), tcp, None, cfg)
    wps = _shape(start, tcp[0], tcp[1], z, grasp.yaw, cfg, Waypoint(name="close", kind="grip", width_m=0.0),
                 clear_z, pts[1:-1])
    # Open above the target, not where the tool starts: the fingers must not spread into whatever stands
    # beside the start (a bottle next to the arm's home pose); the grasp check covers the descent.
    at = next(i for i, wp in enumerate(wps) if wp.name == "traverse") + 1
    wps.insert(at, Waypoint(name="open", kind="release", width_m=grasp.opening_m))
    # The object keeps this turn and this offset relative to the tool until it is put down.
    belief.grasp_offsets[obj.scene_id] = grasp.yaw - obj.yaw_rad
    belief.grasp_shifts[obj.scene_id] = grasp.shift_m
    return Primitive("pick", step.object, None, tuple(wps), yaw_rad=grasp.yaw)


def place_target(belief: Belief, step: MotionStep, cfg: MotionConfig, tool_yaw: float = 0.0,
                 avoid: Sequence[tuple[float, float]] = ()) -> tuple[PlaceTarget, placement.Spot]:
    """Where the held object goes and with which tool yaw and opening; raises when nowhere is clear.
    ``avoid``: tray spots the arm was found not to reach."""
    kind, target = step.target_kind, step.target
    obj = belief.pose_of(step.object)
    depth = _grasp_depth(obj, cfg, belief)
    if kind == "tray" and target:
        bottom = belief.pose_of(target).top_m[2] + cfg.tray_drop_m
        spot = placement.tray_spot(belief, step.object, target, bottom, depth, tool_yaw, avoid)
        what = f"into tray {target}"
    elif kind == "block" and target:
        bottom = belief.pose_of(target).top_m[2] + cfg.place_gap_m
        spot = placement.block_spot(belief, step.object, target, bottom, depth, tool_yaw)
        what = f"on top of {target}"
    elif kind == "region" and target:
        bottom = cfg.place_gap_m
        spot = placement.region_spot(belief, step.object, target, bottom, depth, tool_yaw)
        what = f"in region {target}"
    elif kind == "table" or (kind is None and target is None):
        bottom = cfg.place_gap_m
        spot = placement.table_spot(belief, step.object, cfg.reach_m, bottom, depth, tool_yaw, cfg.stack_reach_m)
        what = "on a free table spot"
    else:
        raise ExecutionError(f"place step for {step.object!r} has target {target!r} of kind {kind!r}, which execution cannot resolve")
    return PlaceTarget(spot.x, spot.y, bottom, what, spot.object_yaw), spot


def place(belief: Belief, step: MotionStep, start: TcpPose, cfg: MotionConfig) -> Primitive:
    obj = belief.pose_of(step.object)
    avoid: list[tuple[float, float]] = []
    while True:
        tgt, spot = place_target(belief, step, cfg, _yaw_of(start), avoid)  # the object turns with the tool
        z = tgt.bottom_z + obj.height_m - _grasp_depth(obj, cfg, belief)
        tcp = along_tool_x(tgt.x, tgt.y, spot.tool_yaw, belief.grasp_shifts.get(obj.scene_id, 0.0))
        pts, clear_z = plan_traverse(belief, _xy(start), tcp, obj, cfg)
        wps = _shape(start, tcp[0], tcp[1], z, spot.tool_yaw, cfg,
                     Waypoint(name="open", kind="release", width_m=spot.opening_m), clear_z, pts[1:-1])
        # A tray spot the arm cannot reach (far side of a tray at the edge of the envelope, a traverse
        # lifted over a bottle): the next spot of the same search, before anything moves.
        if step.target_kind != "tray" or len(avoid) >= MAX_UNREACHED_SPOTS or reachable(wps, cfg):
            break
        avoid.append((spot.x, spot.y))
    return Primitive("place", step.object, step.target, tuple(wps), place=tgt, yaw_rad=spot.tool_yaw)


MAX_UNREACHED_SPOTS = 8


def reachable(wps: Sequence[Waypoint], cfg: MotionConfig) -> bool:
    """Does the UR3 have an inverse-kinematics solution at every posed waypoint (from home, in order)?"""
    from plantorv.execution import kinematics

    tool = tool_transform(cfg)
    q = np.array(kinematics.UR3_HOME_Q)
    for wp in wps:
        if wp.pose is None:
            continue
        sol = kinematics.inverse(wp.pose.transform().matrix(), q, tool)
        if sol is None:
            return False
        q = sol
    return True


def build(belief: Belief, step: MotionStep, start: TcpPose, cfg: MotionConfig) -> Primitive:
    if step.kind == "pick":
        return pick(belief, step, start, cfg)
    return place(belief, step, start, cfg)


def preview(belief: Belief, steps: list[MotionStep] | tuple[MotionStep, ...], start: TcpPose, cfg: MotionConfig) -> list[Primitive]:
    """Every primitive of ``steps`` in order, updating ``belief`` as if each place happened (pass a
    copy to only check that an action can be carried out: this raises before anything moves)."""
    out = []
    for step in steps:
        prim = build(belief, step, start, cfg)
        if prim.place is not None:
            belief.moved(prim.object, prim.place.x, prim.place.y, prim.place.bottom_z, prim.place.yaw)
        out.append(prim)
        start = prim.end_pose
    return out


def park(belief: Belief, start: TcpPose, home_xy: tuple[float, float], cfg: MotionConfig) -> list[Waypoint]:
    """Back over ``home_xy`` at transit height, round the shoulder and over what stands on the way: an arm
    of a multi-arm plan leaves the shared space between its actions (execution.interlock)."""
    sx, sy = _xy(start)
    yaw = _yaw_of(start)
    pts, height = plan_traverse(belief, (sx, sy), home_xy, None, cfg)
    z = max(cfg.transit_z_m, height)
    return [Waypoint(name="rise", kind="move", pose=TcpPose.top_down(sx, sy, z, yaw)),
            *(Waypoint(name="via", kind="move", pose=TcpPose.top_down(x, y, z, yaw)) for x, y in pts[1:-1]),
            Waypoint(name="park", kind="move", pose=TcpPose.top_down(home_xy[0], home_xy[1], z, yaw))]


def home_pose(cfg: MotionConfig, x: float = 0.25, y: float = 0.0) -> TcpPose:
    """Where the tool waits: over the table in front of the robot, at transit height."""
    return TcpPose.top_down(x, y, cfg.transit_z_m, 0.0)


def tool_transform(cfg: MotionConfig) -> np.ndarray:
    """4×4 ``T_flange_tcp`` of the gripper."""
    t = np.eye(4)
    t[2, 3] = cfg.tcp_offset_m
    return t
