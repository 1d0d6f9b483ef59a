"""Where an object is and whether the open 2F-85 can take it: poses, obstacles and the grasp search.

Shared by execution (which grasps at pick time) and knowledge (which asks, when the problem is built,
whether any grasp of an object is clear, and which neighbour would free it). Every object is an
obstacle: its footprint in the table plane (a rotated rectangle, a circle for a cylinder) up to the
height of its top; a tray is its four walls (up to the rim) and its floor. The search tries the
object's own yaw, then (for a near-square footprint) the other pair of faces, centred first, then slid
along the faces, and every opening the stroke allows; the first clear one wins (deterministic).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

from plantorv.geometry.footprint import Footprint
from plantorv.geometry.placing import (
    ELONGATED_RATIO,
    FINGER_CLEARANCE_M,
    FINGER_DEPTH_M,
    FINGER_PAD_WIDTH_M,
    GRIPPER_MAX_WIDTH_M,
    TRAY_WALL_M,
    Tray,
    along_tool_x,
    finger_depth,
    finger_footprints,
    first_hit,
    openings,
    tray_walls,
)


@dataclass(frozen=True, slots=True)
class ObjectPose:
    """An object's belief state: centre of its top surface, footprint extents, yaw, height."""

    scene_id: str
    kind: str
    top_m: tuple[float, float, float]
    yaw_rad: float
    width_m: float  # extent across the fingers (the minor axis)
    length_m: float  # extent along the major axis
    height_m: float
    # An extent an occluder cut short (perception's footprint_cut): the object may reach further there,
    # so a grasp closes across it only when no other is clear.
    width_cut: bool = False
    length_cut: bool = False

    @property
    def xy(self) -> tuple[float, float]:
        return (self.top_m[0], self.top_m[1])

    @property
    def bottom_z(self) -> float:
        # A tray's top_m is the centre of its floor (where things are put), not of its rim.
        return self.top_m[2] - (TRAY_WALL_M if self.kind == "tray" else self.height_m)

    @property
    def rim_z(self) -> float:
        """Height of the highest point (a tray: its rim)."""
        return self.bottom_z + self.height_m if self.kind == "tray" else self.top_m[2]

    def moved_to(self, x: float, y: float, bottom_z: float, yaw: float) -> ObjectPose:
        return replace(self, top_m=(x, y, bottom_z + self.height_m), yaw_rad=yaw)


def wrap_yaw(yaw: float, period: float) -> float:
    """``yaw`` folded into (−period/2, period/2]."""
    y = math.fmod(yaw + period / 2.0, period)
    if y <= 0:
        y += period
    return y - period / 2.0


def yaw_period(length: float, width: float) -> float:
    return math.pi if width > 0 and length / width > ELONGATED_RATIO else math.pi / 2


@dataclass(frozen=True, slots=True)
class Obstacle:
    owner: str  # scene id
    footprint: Footprint
    top_z: float
    part: str = ""  # "wall" / "floor" for the parts of a tray

    def describe(self, names: Mapping[str, str] | None = None) -> str:
        """``names``: scene id → plan symbol, so errors name objects as the plan does (with the id)."""
        who = f"{names[self.owner]} ({self.owner})" if names and self.owner in names else repr(self.owner)
        return f"the wall of tray {who}" if self.part == "wall" else who


ROUND_RATIO = 1.3  # a cylinder's outline is a disc while its measured sides are within this ratio


def pose_footprint(p: ObjectPose, x: float | None = None, y: float | None = None, yaw: float | None = None) -> Footprint:
    """The object's outline, optionally moved to (x, y, yaw)."""
    cx, cy = (p.xy[0] if x is None else x), (p.xy[1] if y is None else y)
    if p.kind == "cylinder" and p.length_m <= ROUND_RATIO * p.width_m:
        r = max(p.length_m, p.width_m) / 2.0
        return Footprint(cx, cy, r, r, 0.0, True)
    # (A 'cylinder' measured far from round is two things seen as one, or one seen in part: its measured
    # rectangle is what is there, a disc of its long side would wall off everything around it.)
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


@dataclass(frozen=True, slots=True)
class Grasp:
    yaw: float  # tool yaw
    opening_m: float
    across_m: float  # object extent between the fingers
    shift_m: float = 0.0  # TCP offset from the object's centre along the tool x axis (along the pads)
    tip_z: float | None = None  # fingertip height when not the one asked for (a shallow grasp)


def hit_names(hits: list[Obstacle], names: Mapping[str, str] | None = None) -> str:
    seen: dict[str, None] = {}
    for h in hits:
        seen.setdefault(h.describe(names), None)
    return ", ".join(seen)


# The pads stay this far inside the face's edge when the grasp slides along it.
PAD_EDGE_MARGIN_M = 0.003


def grasp_shifts(along_m: float) -> list[float]:
    """TCP offsets along the gripped faces to try, centre first: the pads (22 mm long) may sit anywhere
    on the faces, which frees a grasp whose centred fingers would touch a neighbour at one end."""
    s = along_m / 2.0 - FINGER_PAD_WIDTH_M / 2.0 - PAD_EDGE_MARGIN_M
    return [0.0] if s < 0.002 else [0.0, s / 2.0, -s / 2.0, s, -s]


def grasp_depth(p: ObjectPose, finger_depth_m: float = FINGER_DEPTH_M) -> float:
    """How far below ``p``'s top the fingertips close (:func:`plantorv.geometry.placing.finger_depth`)."""
    return finger_depth(p.height_m, finger_depth_m)


# A shallow grasp: a block standing proud of a tray's rim (or of its neighbours) with no room beside it
# down at the usual depth is held by its top part instead, its pads at least this far down its faces.
MIN_FINGER_DEPTH_M = 0.008
SHALLOW_MARGIN_M = 0.003  # fingertips this far above the highest thing they would have touched


def find_grasp(me: ObjectPose, poses: Iterable[ObjectPose], tip_z: float, exclude: Sequence[str] = ()
               ) -> tuple[Grasp | None, list[Obstacle]]:
    """The first clear grasp of ``me`` among ``poses`` (fingertips at ``tip_z``), and everything the
    fingers hit on the way there (empty with no grasp: the object is wider than the stroke). With none
    at ``tip_z``, the fingertips go up over what they hit while :data:`MIN_FINGER_DEPTH_M` of the
    object stays between the pads (the grasp then carries its ``tip_z``)."""
    poses = list(poses)
    grasp, hits = _find_grasp_at(me, poses, tip_z, exclude)
    tip, seen = tip_z, list(hits)
    while grasp is None and hits:
        tip = max(h.top_z for h in hits) + SHALLOW_MARGIN_M
        if me.top_m[2] - tip < MIN_FINGER_DEPTH_M:
            break
        grasp, hits = _find_grasp_at(me, poses, tip, exclude)
        seen += hits
        if grasp is not None:
            return replace(grasp, tip_z=tip), seen
    return grasp, seen


def _find_grasp_at(me: ObjectPose, poses: Iterable[ObjectPose], tip_z: float, exclude: Sequence[str] = ()
                   ) -> tuple[Grasp | None, list[Obstacle]]:
    yaws = [(me.yaw_rad, me.width_m, me.length_m)]
    turned = (wrap_yaw(me.yaw_rad + math.pi / 2, math.pi), me.length_m, me.width_m)
    one_cut = me.width_cut != me.length_cut
    if one_cut:
        # Across an extent an occluder may have cut short only when nothing else is clear: the faces across
        # the other one first (a flag can be wrong; an object hemmed on those faces keeps its old grasp).
        yaws = [turned, *yaws] if me.width_cut else [*yaws, turned]
    elif yaw_period(me.length_m, me.width_m) < math.pi:  # near-square: the other two faces too, least wrist turn first
        yaws.append(turned)
        yaws.sort(key=lambda ya: abs(ya[0]))
    obs = obstacles(poses, {me.scene_id, *exclude}, me.xy, GRIPPER_MAX_WIDTH_M)
    hits: list[Obstacle] = []
    tries: list[tuple[float, float, float, float]] = []  # (|shift| rank, yaw, across, shift)
    for yaw, across, along in yaws:
        shifts = [0.0] if me.kind == "cylinder" else grasp_shifts(along)
        tries += [(abs(sh), yaw, across, sh) for sh in shifts]
    if one_cut:  # every slide of the preferred faces before the other pair
        tries.sort(key=lambda t: (t[1] != yaws[0][0], t[0]))
    else:
        tries.sort(key=lambda t: t[0])  # stable: the yaw order holds within one shift
    for _, yaw, across, shift in tries:
        x, y = along_tool_x(*me.xy, yaw, shift)
        for opening in openings(across):
            hit = first_hit(finger_footprints(x, y, yaw, across / 2.0, opening / 2.0), obs, tip_z, FINGER_CLEARANCE_M)
            if hit is None:
                return Grasp(yaw, opening, across, shift), hits
            hits.append(hit)
    return None, hits
