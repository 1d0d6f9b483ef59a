"""Would the open fingers, or the object being put down, touch anything? Footprints with heights.

Every object in the belief is an obstacle: its footprint in the table plane (a rotated rectangle, a
circle for a cylinder) up to the height of its top. A tray is its four walls (up to the rim) and its
floor. The 2F-85's fingers are two rectangles either side of the TCP along the tool y axis, swept
over the opening they move through (closing onto an object, or opening to release it), so one check
covers the descent with the fingers open and the release.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from plantorv.execution.targets import TRAY_WALL_M, ObjectPose
from plantorv.geometry.placing import (  # noqa: F401  (clearances and finger shapes are shared with knowledge)
    FINGER_CLEARANCE_M,
    OBJECT_CLEARANCE_M,
    Tray,
    finger_footprints,
    first_hit,
    tray_walls,
)
from plantorv.sim.objects import Footprint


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


def tray_parts(p: ObjectPose, wall_m: float = TRAY_WALL_M) -> list[Obstacle]:
    """Four walls up to the rim, and the floor."""
    walls, floor = tray_walls(Tray(p.xy[0], p.xy[1], p.length_m, p.width_m, p.yaw_rad), wall_m)
    return [*(Obstacle(p.scene_id, w, p.rim_z, "wall") for w in walls), Obstacle(p.scene_id, floor, p.top_m[2], "floor")]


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
