"""Traverses at transit height: which way (straight, round the shoulder, round something tall) and how
high (over everything the tool and what it carries sweep over on the way).

* **How high**: the corridor of each leg (the tool's sweep, or what it carries if that is wider) is checked
  against every object's outline; the traverse passes :data:`TRANSIT_CLEARANCE_M` over the tallest one in
  it, with the carried object hanging below the fingertips.
* **Round the shoulder**: a line within ``reach_min_m`` + :data:`VIA_MARGIN_M` of the shoulder axis (a
  singularity, the arm's own base) goes round it through via points.
* **Round something tall**: a bottle in the corridor would lift the traverse to its top plus what is
  carried, which the UR3 cannot reach at the far edge of the table; one via point beside it, on either
  side, is tried and kept when the traverse can then stay lower.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution.clearance import Obstacle, obstacles
from plantorv.execution.targets import Belief, ObjectPose
from plantorv.geometry.footprint import Footprint
from plantorv.geometry.grasping import grasp_depth as geometry_grasp_depth

if TYPE_CHECKING:
    from plantorv.execution.motion import MotionConfig

Point = tuple[float, float]

TRANSIT_CLEARANCE_M = 0.03  # between the lowest point of the tool (or what it carries) and what it passes over
# Half-width of what the tool sweeps on a traverse, seen from above: the open 2F-85 (85 mm stroke plus
# fingers) and its body, with a margin for perception error.
TOOL_SWEEP_HALF_M = 0.07
VIA_MARGIN_M = 0.05  # traverses keep this much beyond the inner reach radius from the shoulder axis
_MAX_VIAS = 3
AROUND_MARGIN_M = 0.02  # between the tool's sweep and the tall object a detour passes


def grasp_depth(obj: ObjectPose, cfg: MotionConfig, belief: Belief | None = None) -> float:
    """How far below ``obj``'s top the fingertips close: as its grasp did, if the belief holds it."""
    if belief is not None and obj.scene_id in belief.grasp_depths:
        return belief.grasp_depths[obj.scene_id]
    return geometry_grasp_depth(obj, cfg.finger_depth_m)


def _sweep_half(belief: Belief, carried: ObjectPose | None) -> float:
    """Half-width of what a traverse sweeps: the tool, or what it carries (off-centre by the grasp's
    slide along the faces) if that is wider."""
    if carried is None:
        return TOOL_SWEEP_HALF_M
    shift = abs(belief.grasp_shifts.get(carried.scene_id, 0.0))
    return max(TOOL_SWEEP_HALF_M, math.hypot(carried.length_m, carried.width_m) / 2.0 + shift + 0.01)


def _corridor(a: Point, b: Point, half: float) -> Footprint:
    return Footprint((a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0, math.dist(a, b) / 2.0 + half, half,
                     math.atan2(b[1] - a[1], b[0] - a[0]), False)


def clear_height(belief: Belief, start_xy: tuple[float, float], end_xy: tuple[float, float],
                  carried: ObjectPose | None, cfg: MotionConfig) -> float:
    """Lowest traverse height that passes over everything the straight traverse from ``start_xy`` to
    ``end_xy`` sweeps over, with what the tool carries hanging below the fingertips (a tall bottle must
    not be swept through at the default height). Only the corridor counts: a bottle elsewhere on the
    table must not lift every traverse out of the UR3's reach at the far edge of the workspace."""
    tops = [o.top_z for o in _in_corridor(belief, start_xy, end_xy, carried)]
    return (max(tops) if tops else 0.0) + _hanging(belief, carried, cfg) + TRANSIT_CLEARANCE_M


def _in_corridor(belief: Belief, a: Point, b: Point, carried: ObjectPose | None) -> list[Obstacle]:
    """Obstacles (all but what is carried) whose outline the straight traverse from ``a`` to ``b`` sweeps."""
    corridor = _corridor(a, b, _sweep_half(belief, carried))
    exclude = {carried.scene_id} if carried is not None else set()
    return [o for o in obstacles(belief.poses.values(), exclude) if corridor.overlaps(o.footprint)]


def _hanging(belief: Belief, carried: ObjectPose | None, cfg: MotionConfig) -> float:
    """How far what the tool carries hangs below the fingertips."""
    return (carried.height_m - grasp_depth(carried, cfg, belief)) if carried is not None else 0.0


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


def route_clear_height(belief: Belief, pts: list[tuple[float, float]], carried: ObjectPose | None, cfg: MotionConfig) -> float:
    return max(clear_height(belief, p, q, carried, cfg) for p, q in zip(pts, pts[1:], strict=False))


def plan_traverse(belief: Belief, start_xy: Point, end_xy: Point, carried: ObjectPose | None,
                  cfg: MotionConfig) -> tuple[list[Point], float]:
    """The traverse's points (start, vias, end) and its clear height."""
    pts = route(start_xy, end_xy, cfg)
    height = route_clear_height(belief, pts, carried, cfg)
    if height <= cfg.transit_z_m or len(pts) != 2:
        return pts, height
    half = _sweep_half(belief, carried)
    lift = _hanging(belief, carried, cfg) + TRANSIT_CLEARANCE_M
    tall = sorted((o for o in _in_corridor(belief, start_xy, end_xy, carried) if o.top_z + lift > cfg.transit_z_m),
                  key=lambda o: -o.top_z)
    (sx, sy), (ex, ey) = start_xy, end_xy
    length = math.hypot(ex - sx, ey - sy)
    if length < 1e-6:
        return pts, height
    nx, ny = -(ey - sy) / length, (ex - sx) / length
    c = cfg.shoulder_xy_m
    for o in tall[:2]:
        f = o.footprint
        off = math.hypot(f.hx, f.hy) + half + AROUND_MARGIN_M
        # The legs to and from the via run at an angle, so they pass closer than the via itself: further out.
        for side, grow in ((1.0, 1.0), (-1.0, 1.0), (1.0, 1.4), (-1.0, 1.4), (1.0, 1.8), (-1.0, 1.8)):
            via = (f.cx + side * grow * off * nx, f.cy + side * grow * off * ny)
            r = math.dist(via, c)
            if not cfg.reach_min_m + VIA_MARGIN_M <= r <= cfg.reach_m[1]:
                continue
            cand = [start_xy, via, end_xy]
            if not _legs_clear(cand, c, cfg.reach_min_m + VIA_MARGIN_M):
                continue
            h = route_clear_height(belief, cand, carried, cfg)
            if h < height - 1e-3:
                pts, height = cand, h
    return pts, height
