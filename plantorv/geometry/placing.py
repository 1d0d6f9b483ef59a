"""Where an object and the open 2F-85 fingers fit in a tray: the one model knowledge and execution share.

Frame: the table plane (robot base frame, metres); heights are base-frame z. A tray is a rectangle
(centre, long x short side, yaw of the long side) with walls :data:`TRAY_WALL_M` thick up to its rim.
An obstacle is anything with a :class:`~plantorv.geometry.footprint.Footprint` and a top height.

Putting an object down at (x, y) is clear when, for the tool yaw squared with the tray or a quarter
turn from it:

- the object's outline keeps :data:`OBJECT_CLEARANCE_M` from every obstacle reaching above its
  bottom (the tray's walls, the objects already in it), and
- both fingers, swept from the object's sides out to the opening (widest first) plus their own
  thickness, keep :data:`FINGER_CLEARANCE_M` from every obstacle reaching above the fingertips.

The candidate spots (:func:`tray_candidates`) are fixed and ordered: the tray's centre (when it is the
only object the plan puts there), equal cells along the long axis, then a fine grid from one end.
Execution takes the first clear one (``plantorv.execution.placement.tray_spot``); knowledge asks whether
any is clear (``plantorv.knowledge.spots.room_in_tray``): the same search, so both say the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from plantorv.geometry.footprint import TRAY_WALL_M, Footprint

__all__ = [
    "ELONGATED_RATIO", "FINGER_CLEARANCE_M", "FINGER_DEPTH_M", "FINGER_PAD_HEIGHT_M", "FINGER_PAD_WIDTH_M", "FINGER_THICKNESS_M",
    "GRIPPER_MAX_WIDTH_M", "GRIP_CLEARANCE_M", "ROOMY_CLEARANCE_M", "MIN_GRIP_MARGIN_M", "OBJECT_CLEARANCE_M", "SLOT_GAP_M",
    "SECOND_SUPPORT_M", "SPOT_STEP_M", "TRAY_DROP_M", "TRAY_WALL_M", "Held", "Placed", "Solid", "Tray", "finger_footprints",
    "first_hit", "openings", "place_at", "slot_centres", "tray_candidates", "tray_search", "tray_walls",
]

# Robotiq 2F-85 (the simulator's contact model and every clearance check use these).
GRIPPER_MAX_WIDTH_M = 0.085  # stroke
FINGER_PAD_WIDTH_M = 0.022  # pad extent along the tool x axis (across the closing direction)
FINGER_THICKNESS_M = 0.010  # finger extent along the closing direction, outside the pad face
FINGER_PAD_HEIGHT_M = 0.02  # how far the pad face reaches up from the fingertip
GRIP_CLEARANCE_M = 0.02  # opening beyond the object's width before closing (and when releasing)
ROOMY_CLEARANCE_M = 0.036  # ... or this much, where the neighbours leave room
MIN_GRIP_MARGIN_M = 0.005  # the stroke must exceed the object by this much
# Knowledge's graspable(O) keeps a wider margin for perception and approach error: the narrow side may be
# at most the stroke minus this (relations.lp's gripper_open_mm - grip_margin_mm; a test holds them equal).
GRASPABLE_MARGIN_M = 0.010
# Major/minor extent above which an object is a bar: gripped across its short side only (yaw mod 180°);
# up to it, execution may grip either pair of faces.
ELONGATED_RATIO = 1.5
# Kept between the fingers and anything else: covers a few millimetres of perception error.
FINGER_CLEARANCE_M = 0.004
# Kept between an object put down and its neighbours (and a tray's walls).
OBJECT_CLEARANCE_M = 0.005
# Defaults of execution's motion config that decide the fingertip height at a tray place.
FINGER_DEPTH_M = 0.015  # how far below an object's top the fingertips close
TRAY_DROP_M = 0.01  # release this far above a tray floor
SPOT_STEP_M = 0.004  # candidate spacing
# Set down on a block, a neighbour whose top is this close below the bottom of what is put down would
# carry it too (resting on two things, it tilts): it is in the way like a taller one (Held.flush_m).
SECOND_SUPPORT_M = 0.005
SLOT_GAP_M = 0.012  # extra gap between tray cells, so neighbours stay apart in the next photo


class Solid(Protocol):
    """An obstacle: an outline in the table plane and the height of its top."""

    @property
    def footprint(self) -> Footprint: ...

    @property
    def top_z(self) -> float: ...


S = TypeVar("S", bound=Solid)


@dataclass(frozen=True, slots=True)
class Box:
    """A plain obstacle (knowledge's view of an object: no owner, no parts)."""

    footprint: Footprint
    top_z: float


@dataclass(frozen=True, slots=True)
class Tray:
    cx: float
    cy: float
    length_m: float  # long side
    width_m: float  # short side
    yaw_rad: float  # of the long side


@dataclass(frozen=True, slots=True)
class Held:
    """The object being put down, as it hangs in the gripper."""

    length_m: float
    width_m: float
    circle: bool  # a cylinder: its outline is a disc of the larger side
    across_m: float  # extent between the fingers
    offset_rad: float  # tool yaw minus object yaw of the grasp (0 or a quarter turn)
    bottom_z: float  # where its bottom is released
    tip_z: float  # fingertip height at the release
    shift_m: float = 0.0  # TCP offset from the object's centre along the tool x axis (a grasp slid along the faces)
    flush_m: float = -1e-3  # neighbours whose top is less than this below its bottom are in the way

    def body(self, x: float, y: float, yaw: float) -> Footprint:
        if self.circle:
            r = max(self.length_m, self.width_m) / 2.0
            return Footprint(x, y, r, r, 0.0, True)
        return Footprint(x, y, self.length_m / 2.0, self.width_m / 2.0, yaw, False)


@dataclass(frozen=True, slots=True)
class Placed:
    x: float
    y: float
    tool_yaw: float
    object_yaw: float
    opening_m: float


def finger_depth(height_m: float, finger_depth_m: float = FINGER_DEPTH_M) -> float:
    """How far below an object's top the fingertips close: ``finger_depth_m``, at most half its height."""
    return min(finger_depth_m, height_m / 2.0) if height_m > 0 else 0.0


def along_tool_x(x: float, y: float, tool_yaw: float, d: float) -> tuple[float, float]:
    """(x, y) moved ``d`` along the tool x axis at ``tool_yaw``: where the TCP is for a grasp slid ``d``
    along the gripped faces from the object's centre."""
    return x + d * math.cos(tool_yaw), y + d * math.sin(tool_yaw)


def openings(across_m: float) -> list[float]:
    """Openings to try, widest first; none when the object does not fit the stroke. Where there is room
    the fingers open :data:`ROOMY_CLEARANCE_M` beyond the object: a size measured short by a few
    millimetres (a block over a hidden one, its sides in shadow) must not put a finger on its top."""
    if across_m > GRIPPER_MAX_WIDTH_M - MIN_GRIP_MARGIN_M:
        return []
    out: list[float] = []
    for extra in (ROOMY_CLEARANCE_M, GRIP_CLEARANCE_M, GRIP_CLEARANCE_M / 2.0):
        o = min(across_m + extra, GRIPPER_MAX_WIDTH_M)
        if not out or o < out[-1] - 1e-6:
            out.append(o)
    return out


def finger_footprints(x: float, y: float, yaw: float, inner_half_m: float, open_half_m: float) -> tuple[Footprint, Footprint]:
    """Both fingers swept from their pad faces at ``inner_half_m`` out to the opening ``open_half_m``
    from the TCP (plus the finger's own thickness); they close along the tool y axis."""
    lo = max(min(inner_half_m, open_half_m), 0.0)
    hi = max(inner_half_m, open_half_m) + FINGER_THICKNESS_M
    mid, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    bx, by = -math.sin(yaw), math.cos(yaw)
    return (Footprint(x - mid * bx, y - mid * by, FINGER_PAD_WIDTH_M / 2.0, half, yaw, False),
            Footprint(x + mid * bx, y + mid * by, FINGER_PAD_WIDTH_M / 2.0, half, yaw, False))


def first_hit(shapes: Sequence[Footprint], obs: Sequence[S], above_z: float, clearance_m: float) -> S | None:
    """The first obstacle reaching above ``above_z`` that comes within ``clearance_m`` of a shape."""
    for o in obs:
        if o.top_z <= above_z:
            continue
        f = o.footprint
        for s in shapes:
            # Bounding circles first: most obstacles are nowhere near, and the exact test is costlier.
            if math.hypot(s.cx - f.cx, s.cy - f.cy) > math.hypot(s.hx, s.hy) + math.hypot(f.hx, f.hy) + clearance_m:
                continue
            if (s.overlaps(f, clearance_m) if s.circle or f.circle else _rects_overlap(s, f, clearance_m)):
                return o
    return None


def _rects_overlap(a: Footprint, b: Footprint, clearance: float) -> bool:
    """:meth:`Footprint.overlaps` for two rectangles, in plain floats (the search calls it ~10^5 times).

    Separating axes: the four edge normals; a rectangle's projection on a unit axis n is its centre's
    projection ± (hx |u·n| + hy |v·n|) for its own axes u, v.
    """
    ca, sa, cb, sb = math.cos(a.yaw), math.sin(a.yaw), math.cos(b.yaw), math.sin(b.yaw)
    dx, dy = b.cx - a.cx, b.cy - a.cy
    for nx, ny in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = a.hx * abs(ca * nx + sa * ny) + a.hy * abs(-sa * nx + ca * ny)
        rb = b.hx * abs(cb * nx + sb * ny) + b.hy * abs(-sb * nx + cb * ny)
        gap = abs(dx * nx + dy * ny) - ra - rb  # distance between the projections (negative: they overlap)
        if gap + 1e-9 >= clearance:
            return False
    return True


def tray_walls(tray: Tray, wall_m: float = TRAY_WALL_M) -> tuple[list[Footprint], Footprint]:
    """The four walls of a tray and its floor (inside the walls)."""
    c, s = math.cos(tray.yaw_rad), math.sin(tray.yaw_rad)
    hl, hw = tray.length_m / 2.0, tray.width_m / 2.0
    walls = []
    for side in (-1.0, 1.0):
        du, dv = side * (hl - wall_m / 2.0), side * (hw - wall_m / 2.0)
        walls.append(Footprint(tray.cx + du * c, tray.cy + du * s, wall_m / 2.0, hw, tray.yaw_rad, False))
        walls.append(Footprint(tray.cx - dv * s, tray.cy + dv * c, hl, wall_m / 2.0, tray.yaw_rad, False))
    floor = Footprint(tray.cx, tray.cy, max(hl - wall_m, 0.0), max(hw - wall_m, 0.0), tray.yaw_rad, False)
    return walls, floor


def place_at(held: Held, x: float, y: float, base_yaw: float, obs: Sequence[S], hits: list[S] | None = None) -> Placed | None:
    """The first tool yaw (``base_yaw``, then a quarter turn) and opening at which putting ``held``
    down at (x, y) touches nothing; what was in the way is appended to ``hits``."""
    for tool_yaw in (base_yaw, base_yaw + math.pi / 2):
        obj_yaw = tool_yaw - held.offset_rad
        hit = first_hit([held.body(x, y, obj_yaw)], obs, held.bottom_z - held.flush_m, OBJECT_CLEARANCE_M)
        if hit is not None:
            if hits is not None:
                hits.append(hit)
            continue  # a quarter turn changes only a non-square body's outline; try it anyway
        tx, ty = along_tool_x(x, y, tool_yaw, held.shift_m)
        for opening in openings(held.across_m) or [GRIPPER_MAX_WIDTH_M]:
            fingers = finger_footprints(tx, ty, tool_yaw, held.across_m / 2.0, opening / 2.0)
            hit = first_hit(fingers, obs, held.tip_z, FINGER_CLEARANCE_M)
            if hit is None:
                return Placed(x, y, tool_yaw, obj_yaw, opening)
            if hits is not None:
                hits.append(hit)
    return None


def slot_centres(inner_half_m: float, length_m: float, width_m: float) -> list[float]:
    """Centres (along the tray's long axis) of equal cells that each hold one object."""
    # Fingers close across the tray's short axis (the spot check verifies that), so along the long axis a
    # cell needs the object, the object clearance and a margin for the next photo to see a gap.
    cell = max(length_m, width_m) + 2 * OBJECT_CLEARANCE_M + SLOT_GAP_M
    k = int(2 * inner_half_m // cell) if cell > 0 else 0
    if k < 2:
        return []
    step = 2 * inner_half_m / k
    return [-inner_half_m + (i + 0.5) * step for i in range(k)]


def tray_candidates(tray: Tray, length_m: float, width_m: float, *, centre_first: bool,
                    wall_m: float = TRAY_WALL_M) -> Iterator[tuple[float, float]]:
    """Candidate centres (table plane) for an object of (length, width) in ``tray``, in search order."""
    ax = np.array([math.cos(tray.yaw_rad), math.sin(tray.yaw_rad)])
    ay = np.array([-ax[1], ax[0]])
    ctr = np.array([tray.cx, tray.cy])
    half = min(width_m, length_m) / 2.0 + OBJECT_CLEARANCE_M
    hu = max(tray.length_m / 2.0 - wall_m - half, 0.0)
    hv = max(tray.width_m / 2.0 - wall_m - half, 0.0)
    us = np.linspace(-hu, hu, max(2, int(2 * hu / SPOT_STEP_M) + 1)) if hu > 0 else np.zeros(1)
    vs = sorted(np.linspace(-hv, hv, max(2, int(2 * hv / SPOT_STEP_M) + 1)) if hv > 0 else np.zeros(1), key=abs)
    slots = slot_centres(tray.length_m / 2.0 - wall_m, length_m, width_m)
    if centre_first and not slots:
        # The only object the plan puts here, in a tray with one cell for it: the middle, away from every
        # wall. With cells for two, it takes the first cell all the same, so a later attempt (an object
        # the first photo missed) still finds room beside it.
        yield tray.cx, tray.cy
    # Slot centres first: objects stand well apart and off the walls, so a later photo separates them
    # and the tray keeps room for the next one. Then the fine grid.
    for u in slots:
        p = ctr + u * ax
        yield float(p[0]), float(p[1])
    for u in us:
        for v in vs:
            p = ctr + u * ax + v * ay
            yield float(p[0]), float(p[1])


def tray_search(tray: Tray, held: Held, obs: Sequence[S], base_yaw: float, *, centre_first: bool = False,
                hits: list[S] | None = None, wall_m: float = TRAY_WALL_M,
                accept: Callable[[Placed], bool] | None = None) -> Placed | None:
    """The first clear candidate for ``held`` in ``tray`` among obstacles ``obs`` (which must include
    the tray's own walls) that ``accept`` takes (execution: the arm reaches it), or None."""
    for x, y in tray_candidates(tray, held.length_m, held.width_m, centre_first=centre_first, wall_m=wall_m):
        spot = place_at(held, x, y, base_yaw, obs, hits)
        if spot is not None and (accept is None or accept(spot)):
            return spot
    return None
