"""Motion primitives with one fixed, inspectable shape.

pick:  open → rise (to transit height) → [via] → traverse → approach (straight down to approach height)
       → descend (slow) → close → retreat (straight up)
place: rise → [via] → traverse → approach → descend (slow) → open → retreat

Every move is a straight line (ur_rtde's moveL) and keeps the tool pointing straight down. A traverse
whose line would pass within ``MotionConfig.reach_min_m`` + ``VIA_MARGIN_M`` of the shoulder axis (where
the arm meets a singularity or its own base) goes round it instead: "via" waypoints at transit height
on the far side of the axis' neighbourhood, so every leg stays outside the inner radius, and the
traverse height clears every leg's corridor. ``describe`` prints the waypoint list, which is what
a dry run shows and what the robot receives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution import placement
from plantorv.execution.clearance import obstacles
from plantorv.execution.poses import TcpPose, Waypoint
from plantorv.execution.safety import SafetyLimits
from plantorv.execution.targets import Belief, ObjectPose
from plantorv.geometry.placing import FINGER_DEPTH_M, TRAY_DROP_M
from plantorv.model.base import Frozen
from plantorv.model.transform import Transform
from plantorv.planning.plan import MotionStep
from plantorv.sim.objects import Footprint

# Robotiq 2F-85 with its coupling: flange → fingertip centre along tool z.
ROBOTIQ_2F85_TCP_OFFSET_M = 0.174


class MotionConfig(Frozen):
    transit_z_m: float = 0.16  # height of every traverse (a UR3 with a 2F-85 reaches 0.45 m out at this height)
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


def _grasp_depth(obj: ObjectPose, cfg: MotionConfig) -> float:
    return min(cfg.finger_depth_m, obj.height_m / 2.0) if obj.height_m > 0 else 0.0


TRANSIT_CLEARANCE_M = 0.03  # between the lowest point of the tool (or what it carries) and what it passes over
# Half-width of what the tool sweeps on a traverse, seen from above: the open 2F-85 (85 mm stroke plus
# fingers) and its body, with a margin for perception error.
TOOL_SWEEP_HALF_M = 0.07


def _clear_height(belief: Belief, start_xy: tuple[float, float], end_xy: tuple[float, float],
                  carried: ObjectPose | None, cfg: MotionConfig) -> float:
    """Lowest traverse height that passes over everything the straight traverse from ``start_xy`` to
    ``end_xy`` sweeps over, with what the tool carries hanging below the fingertips (a tall bottle must
    not be swept through at the default height). Only the corridor counts: a bottle elsewhere on the
    table must not lift every traverse out of the UR3's reach at the far edge of the workspace."""
    half = TOOL_SWEEP_HALF_M
    if carried is not None:
        # What it carries hangs off-centre by the grasp's slide along the faces.
        half = max(half, math.hypot(carried.length_m, carried.width_m) / 2.0 + abs(belief.grasp_shifts.get(carried.scene_id, 0.0)) + 0.01)
    (sx, sy), (ex, ey) = start_xy, end_xy
    corridor = Footprint((sx + ex) / 2.0, (sy + ey) / 2.0, math.hypot(ex - sx, ey - sy) / 2.0 + half, half,
                         math.atan2(ey - sy, ex - sx), False)
    exclude = {carried.scene_id} if carried is not None else set()
    tops = [o.top_z for o in obstacles(belief.poses.values(), exclude) if corridor.overlaps(o.footprint)]
    hanging = (carried.height_m - _grasp_depth(carried, cfg)) if carried is not None else 0.0
    return (max(tops) if tops else 0.0) + hanging + TRANSIT_CLEARANCE_M


VIA_MARGIN_M = 0.05  # traverses keep this much beyond the inner reach radius from the shoulder axis
_MAX_VIAS = 3


def closest_approach(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]) -> float:
    """Distance from ``c`` to the segment ``a``–``b`` (all in the table plane)."""
    d = np.subtract(b, a)
    dd = float(d @ d)
    t = 0.0 if dd < 1e-12 else min(1.0, max(0.0, float(np.subtract(c, a) @ d) / dd))
    return math.hypot(a[0] + t * d[0] - c[0], a[1] + t * d[1] - c[1])


def _legs_clear(route: list[tuple[float, float]], c: tuple[float, float], safe: float) -> bool:
    # A leg may start or end inside the safe radius (an object close to the base), but not dip below its ends.
    return all(closest_approach(p, q, c) >= min(safe, math.dist(p, c), math.dist(q, c)) - 1e-3
               for p, q in zip(route, route[1:], strict=False))


def route(start_xy: tuple[float, float], end_xy: tuple[float, float], cfg: MotionConfig) -> list[tuple[float, float]]:
    """The traverse as points in the table plane: start, any via points, end.

    A straight line is kept unless it passes within ``reach_min_m + VIA_MARGIN_M`` of the shoulder
    axis; then via points go on the arc round the axis (on the side the line passes), evenly in angle,
    at a radius that keeps every leg outside that circle."""
    c = cfg.shoulder_xy_m
    safe = cfg.reach_min_m + VIA_MARGIN_M
    direct = [start_xy, end_xy]
    if _legs_clear(direct, c, safe):
        return direct
    a0, a1 = math.atan2(start_xy[1] - c[1], start_xy[0] - c[0]), math.atan2(end_xy[1] - c[1], end_xy[0] - c[0])
    sweep = (a1 - a0 + math.pi) % (2 * math.pi) - math.pi  # the short way round: the side the line passes
    if abs(abs(sweep) - math.pi) < 1e-6:
        # Straight through the axis: both sides are as long; pick one deterministically.
        sweep = math.pi if math.sin(a0) < 0 else -math.pi
    r0, r1 = math.dist(start_xy, c), math.dist(end_xy, c)
    outer = max(r0, r1, cfg.reach_m[1])
    for n in range(1, _MAX_VIAS + 1):
        # Two points at radius r, an angle 2h apart, join by a line at r·cos(h) from the axis.
        floor_r = safe / math.cos(abs(sweep) / (n + 1) / 2.0) + 1e-3
        for grow in (1.0, 1.1, 1.25):
            fs = [k / (n + 1) for k in range(1, n + 1)]
            radii = [max(r0 + f * (r1 - r0), floor_r) * grow for f in fs]
            if max(radii) > outer:
                break
            vias = [(c[0] + r * math.cos(a0 + sweep * f), c[1] + r * math.sin(a0 + sweep * f)) for r, f in zip(radii, fs, strict=True)]
            out = [start_xy, *vias, end_xy]
            if _legs_clear(out, c, safe):
                return out
    raise ExecutionError(
        f"the traverse from ({start_xy[0]:.3f}, {start_xy[1]:.3f}) to ({end_xy[0]:.3f}, {end_xy[1]:.3f}) passes "
        f"{closest_approach(start_xy, end_xy, c):.3f} m from the shoulder axis and no detour within reach keeps "
        f"{safe:.3f} m from it; move the objects further from the robot's base"
    )


def _route_clear_height(belief: Belief, pts: list[tuple[float, float]], carried: ObjectPose | None, cfg: MotionConfig) -> float:
    return max(_clear_height(belief, p, q, carried, cfg) for p, q in zip(pts, pts[1:], strict=False))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _shape(start: TcpPose, x: float, y: float, z: float, yaw: float, cfg: MotionConfig, action: Waypoint,
           clear_z: float = 0.0, vias: list[tuple[float, float]] | None = None) -> list[Waypoint]:
    transit = max(cfg.transit_z_m, z + cfg.approach_m + 0.02, clear_z)
    sx, sy = float(start.position_m[0]), float(start.position_m[1])
    start_yaw = _yaw_of(start)
    above = TcpPose.top_down(x, y, z + cfg.approach_m, yaw)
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
    tcp = (obj.xy[0] + grasp.shift_m * math.cos(grasp.yaw), obj.xy[1] + grasp.shift_m * math.sin(grasp.yaw))
    pts = route(_xy(start), tcp, cfg)
    wps = _shape(start, tcp[0], tcp[1], z, grasp.yaw, cfg, Waypoint(name="close", kind="grip", width_m=0.0),
                 _route_clear_height(belief, pts, None, cfg), pts[1:-1])
    wps.insert(0, Waypoint(name="open", kind="release", width_m=grasp.opening_m))
    # The object keeps this turn and this offset relative to the tool until it is put down.
    belief.grasp_offsets[obj.scene_id] = grasp.yaw - obj.yaw_rad
    belief.grasp_shifts[obj.scene_id] = grasp.shift_m
    return Primitive("pick", step.object, None, tuple(wps), yaw_rad=grasp.yaw)


def place_target(belief: Belief, step: MotionStep, cfg: MotionConfig, tool_yaw: float = 0.0) -> tuple[PlaceTarget, placement.Spot]:
    """Where the held object goes and with which tool yaw and opening; raises when nowhere is clear."""
    kind, target = step.target_kind, step.target
    obj = belief.pose_of(step.object)
    depth = _grasp_depth(obj, cfg)
    if kind == "tray" and target:
        bottom = belief.pose_of(target).top_m[2] + cfg.tray_drop_m
        spot = placement.tray_spot(belief, step.object, target, bottom, depth, tool_yaw)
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
        spot = placement.table_spot(belief, step.object, cfg.reach_m, bottom, depth, tool_yaw)
        what = "on a free table spot"
    else:
        raise ExecutionError(f"place step for {step.object!r} has target {target!r} of kind {kind!r}, which execution cannot resolve")
    return PlaceTarget(spot.x, spot.y, bottom, what, spot.object_yaw), spot


def place(belief: Belief, step: MotionStep, start: TcpPose, cfg: MotionConfig) -> Primitive:
    obj = belief.pose_of(step.object)
    tgt, spot = place_target(belief, step, cfg, _yaw_of(start))  # the object turns with the tool
    z = tgt.bottom_z + obj.height_m - _grasp_depth(obj, cfg)
    shift = belief.grasp_shifts.get(obj.scene_id, 0.0)
    tcp = (tgt.x + shift * math.cos(spot.tool_yaw), tgt.y + shift * math.sin(spot.tool_yaw))
    pts = route(_xy(start), tcp, cfg)
    wps = _shape(start, tcp[0], tcp[1], z, spot.tool_yaw, cfg, Waypoint(name="open", kind="release", width_m=spot.opening_m),
                 _route_clear_height(belief, pts, obj, cfg), pts[1:-1])
    return Primitive("place", step.object, step.target, tuple(wps), place=tgt, yaw_rad=spot.tool_yaw)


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


def home_pose(cfg: MotionConfig, x: float = 0.25, y: float = 0.0) -> TcpPose:
    """Where the tool waits: over the table in front of the robot, at transit height."""
    return TcpPose.top_down(x, y, cfg.transit_z_m, 0.0)


def tool_transform(cfg: MotionConfig) -> np.ndarray:
    """4×4 ``T_flange_tcp`` of the gripper."""
    t = np.eye(4)
    t[2, 3] = cfg.tcp_offset_m
    return t
