"""Would the open fingers, or the object being put down, touch anything? Footprints with heights.

Every object in the belief is an obstacle: its footprint in the table plane (a rotated rectangle, a
circle for a cylinder) up to the height of its top. A tray is its four walls (up to the rim) and its
floor. The 2F-85's fingers are two rectangles either side of the TCP along the tool y axis, swept
over the opening they move through (closing onto an object, or opening to release it), so one check
covers the descent with the fingers open and the release.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from plantorv.execution.robot import FINGER_PAD_WIDTH_M, FINGER_THICKNESS_M
from plantorv.execution.targets import TRAY_WALL_M, ObjectPose
from plantorv.sim.objects import Footprint

# Kept between the fingers and anything else: covers a few millimetres of perception error.
FINGER_CLEARANCE_M = 0.004
# Kept between an object put down and its neighbours (and a tray's walls).
OBJECT_CLEARANCE_M = 0.005


@dataclass(frozen=True, slots=True)
class Obstacle:
    owner: str  # scene id
    footprint: Footprint
    top_z: float
    part: str = ""  # "wall" / "floor" for the parts of a tray

    def describe(self) -> str:
        return f"the wall of tray {self.owner!r}" if self.part == "wall" else repr(self.owner)


def pose_footprint(p: ObjectPose, x: float | None = None, y: float | None = None, yaw: float | None = None) -> Footprint:
    """The object's outline, optionally moved to (x, y, yaw)."""
    cx, cy = (p.xy[0] if x is None else x), (p.xy[1] if y is None else y)
    if p.kind == "cylinder":
        r = max(p.length_m, p.width_m) / 2.0
        return Footprint(cx, cy, r, r, 0.0, True)
    return Footprint(cx, cy, p.length_m / 2.0, p.width_m / 2.0, p.yaw_rad if yaw is None else yaw, False)


def _axes(yaw: float) -> tuple[tuple[float, float], tuple[float, float]]:
    c, s = math.cos(yaw), math.sin(yaw)
    return (c, s), (-s, c)


def tray_parts(p: ObjectPose, wall_m: float = TRAY_WALL_M) -> list[Obstacle]:
    """Four walls up to the rim, and the floor."""
    (ax, ay), (bx, by) = _axes(p.yaw_rad)
    hl, hw = p.length_m / 2.0, p.width_m / 2.0
    rim = p.rim_z
    parts = []
    for side in (-1.0, 1.0):
        du, dv = side * (hl - wall_m / 2.0), side * (hw - wall_m / 2.0)
        parts.append(Obstacle(p.scene_id, Footprint(p.xy[0] + du * ax, p.xy[1] + du * ay, wall_m / 2.0, hw, p.yaw_rad, False), rim, "wall"))
        parts.append(Obstacle(p.scene_id, Footprint(p.xy[0] + dv * bx, p.xy[1] + dv * by, hl, wall_m / 2.0, p.yaw_rad, False), rim, "wall"))
    floor = Footprint(p.xy[0], p.xy[1], max(hl - wall_m, 0.0), max(hw - wall_m, 0.0), p.yaw_rad, False)
    parts.append(Obstacle(p.scene_id, floor, p.top_m[2], "floor"))
    return parts


def obstacles(poses: Iterable[ObjectPose], exclude: set[str], near: tuple[float, float] | None = None, within_m: float = math.inf) -> list[Obstacle]:
    """Obstacles of every pose not in ``exclude`` whose outline comes within ``within_m`` of ``near``."""
    out: list[Obstacle] = []
    for p in poses:
        if p.scene_id in exclude:
            continue
        if near is not None and math.hypot(p.xy[0] - near[0], p.xy[1] - near[1]) > within_m + math.hypot(p.length_m, p.width_m) / 2.0:
            continue
        if p.kind == "tray":
            out.extend(tray_parts(p))
        else:
            out.append(Obstacle(p.scene_id, pose_footprint(p), p.top_m[2]))
    return out


def finger_footprints(x: float, y: float, yaw: float, inner_half_m: float, open_half_m: float) -> tuple[Footprint, Footprint]:
    """Both fingers swept from their pad faces at ``inner_half_m`` out to the opening ``open_half_m``
    from the TCP (plus the finger's own thickness)."""
    lo = max(min(inner_half_m, open_half_m), 0.0)
    hi = max(inner_half_m, open_half_m) + FINGER_THICKNESS_M
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    _, (bx, by) = _axes(yaw)
    return tuple(  # type: ignore[return-value]
        Footprint(x + side * mid * bx, y + side * mid * by, FINGER_PAD_WIDTH_M / 2.0, half, yaw, False) for side in (-1.0, 1.0)
    )


def first_hit(shapes: Sequence[Footprint], obs: Sequence[Obstacle], above_z: float, clearance_m: float) -> Obstacle | None:
    """The first obstacle reaching above ``above_z`` that comes within ``clearance_m`` of a shape."""
    for o in obs:
        if o.top_z <= above_z:
            continue
        f = o.footprint
        for s in shapes:
            # Bounding circles first: most obstacles are nowhere near, and the exact test is costlier.
            if math.hypot(s.cx - f.cx, s.cy - f.cy) > math.hypot(s.hx, s.hy) + math.hypot(f.hx, f.hy) + clearance_m:
                continue
            if s.overlaps(f, clearance_m):
                return o
    return None
