"""Free spots on a tray's floor: is there room for one more object and the 2F-85's fingers?

**A tray whose turn is known** (perception's ``footprint_yaw_rad``, base-frame positions):
:func:`room_in_tray` runs execution's own tray search, :func:`plantorv.geometry.placing.tray_search`
(same candidates, same object and finger clearances, same tool yaws), on the scene's outlines: the
tray's walls and every object near it as its turned footprint rectangle with its top height. The
object to add is gripped across its short side, a near-square one across either side (execution
decides at pick time), and released :data:`~plantorv.geometry.placing.TRAY_DROP_M` above the floor,
so its fingertips clear whatever is lower than them. Room here means execution finds a spot, and no
room that it finds none. ``facts`` asks it for the largest graspable objects not yet in the tray (one
room(T) fact must hold for whichever of them the plan puts there), skipping any that would not fit the
tray even empty.

**A tray whose turn is unknown** (a box only, e.g. a ground-truth or hand-written scene): the older,
more conservative grid search below, axis-aligned as the scene's sizes are. What it can be sure of, it
uses; what it cannot, it assumes the worst:

- **The floor.** The tray's outline is its footprint rectangle (``SceneObject.footprint_m``, long x
  short) turned by the yaw that best explains its axis-aligned box; without a footprint, the box itself
  (an unturned tray). The box does not tell a turn by +yaw from one by -yaw, so a spot must lie on the
  floor (outline minus :data:`TRAY_WALL_M`) under *both* readings, and inside the box.
- **What is in it.** Every object whose box reaches over the tray's box is an obstacle with its whole
  axis-aligned box (which contains the object however it is turned).
- **The object to add.** Its footprint plus room for the fingers: the 2F-85 closes across one side of
  the footprint; each finger is :data:`FINGER_THICKNESS_M` thick, opens :data:`RELEASE_TRAVEL_M`
  further to let go, and keeps :data:`CLEARANCE_M` from anything. Which side the executor grips is
  decided later (at pick time, from the clearance around the object on the table), so the spot must
  admit every grip the stroke allows: a square block needs finger room on all four sides. The object
  may be turned a quarter turn (the tool turns with it).

So a 40 mm block needs an 80 x 80 mm square: a 15 x 11 cm floor with a 4 cm block at its centre has
~5.5 cm either side and no room; with that block pushed to one end, it has room.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from plantorv.geometry import placing
from plantorv.geometry.footprint import Footprint
from plantorv.geometry.placing import FINGER_PAD_WIDTH_M, FINGER_THICKNESS_M, TRAY_WALL_M
from plantorv.model.scene import SceneObject

# Each finger moves this far out to release (execution opens at least 10 mm wider than the object).
RELEASE_TRAVEL_M = 0.005
# Kept between the object or a finger and anything else: perception and placement error.
CLEARANCE_M = 0.005
# The widest side the gripper can close across: the 2F-85's stroke less the graspable margin.
MAX_GRIP_M = round(placing.GRIPPER_MAX_WIDTH_M - placing.GRASPABLE_MARGIN_M, 6)
# Candidate spacing of the grid search, and of the tray-yaw estimate.
SPOT_STEP_M = 0.005
YAW_STEP_DEG = 0.5


@dataclass(frozen=True)
class Box:
    """An axis-aligned rectangle in the table plane: centre and full sides (metres)."""

    cx: float
    cy: float
    sx: float
    sy: float


@dataclass(frozen=True)
class Floor:
    """A tray's usable floor: centre, box, inner half-sides and the yaw of its long side (0..90°)."""

    cx: float
    cy: float
    box_sx: float
    box_sy: float
    half_long: float
    half_short: float
    yaw_rad: float  # the outline is turned by +yaw or by -yaw; spots must fit both


@dataclass(frozen=True)
class Spot:
    """A free spot: the centre of the object, and whether its footprint's long side runs along x."""

    x: float
    y: float
    long_along_x: bool


def _yaw_from_box(long_m: float, short_m: float, sx: float, sy: float) -> float:
    """The yaw in [0, 90°] of the long side whose turned rectangle's box best matches (sx, sy)."""
    n = int(round(90.0 / YAW_STEP_DEG))
    yaws = np.radians(np.arange(n + 1) * YAW_STEP_DEG)
    c, s = np.cos(yaws), np.sin(yaws)
    err = (long_m * c + short_m * s - sx) ** 2 + (long_m * s + short_m * c - sy) ** 2
    return float(yaws[int(np.argmin(err))])  # argmin: the first (smallest yaw) on ties


def tray_floor(center_xy: tuple[float, float], size_xy: tuple[float, float],
               footprint: tuple[float, float] | None = None, wall_m: float = TRAY_WALL_M) -> Floor:
    """The floor of a tray with box ``size_xy`` at ``center_xy`` and, if known, footprint (long, short)."""
    sx, sy = float(size_xy[0]), float(size_xy[1])
    if footprint is not None:
        long_m, short_m = max(footprint), min(footprint)
        yaw = _yaw_from_box(long_m, short_m, sx, sy)
    else:  # no outline known: the box is the outline
        long_m, short_m = max(sx, sy), min(sx, sy)
        yaw = 0.0 if sx >= sy else math.pi / 2
    return Floor(float(center_xy[0]), float(center_xy[1]), sx, sy,
                 max(long_m / 2.0 - wall_m, 0.0), max(short_m / 2.0 - wall_m, 0.0), yaw)


def clearance(footprint: tuple[float, float], max_grip_m: float = MAX_GRIP_M) -> tuple[float, float]:
    """Sides (along the object's long side, along its short side) of the room an object needs.

    The union of the room for every grip the stroke allows (across the short side, across the long
    side); an object too wide to grip either way gets the room of the short-side grip.
    """
    long_m, short_m = max(footprint), min(footprint)
    finger = RELEASE_TRAVEL_M + FINGER_THICKNESS_M + CLEARANCE_M  # beyond the object, per finger

    def room(across: float, along: float) -> tuple[float, float]:  # (across the fingers, along the pads)
        return across + 2 * finger, max(along, FINGER_PAD_WIDTH_M) + 2 * CLEARANCE_M

    a_short, b_short = room(short_m, long_m)  # fingers on the long faces
    grips = [(b_short, a_short)]  # (along long side, along short side)
    if long_m <= max_grip_m:
        a_long, b_long = room(long_m, short_m)
        grips.append((a_long, b_long))
    return max(g[0] for g in grips), max(g[1] for g in grips)


@lru_cache(maxsize=256)
def _floor_candidates(floor_key: tuple[float, ...], need: tuple[float, float], step: float) -> tuple[np.ndarray, np.ndarray]:
    """Candidate centres (relative to the tray centre) where the room fits the floor, per orientation.

    Cached by geometry only: every tray of the same size, turn and object size shares the grid.
    """
    box_sx, box_sy, a, b, yaw = floor_key
    nx, ny = int(math.floor(box_sx / 2.0 / step)), int(math.floor(box_sy / 2.0 / step))
    gx, gy = np.meshgrid(np.arange(-nx, nx + 1) * step, np.arange(-ny, ny + 1) * step, indexing="ij")
    px, py = gx.ravel(), gy.ravel()  # x-major order: deterministic
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    out = []
    for hx, hy in ((need[0] / 2.0, need[1] / 2.0), (need[1] / 2.0, need[0] / 2.0)):
        ok = (np.abs(px) + hx <= box_sx / 2.0 + 1e-9) & (np.abs(py) + hy <= box_sy / 2.0 + 1e-9)
        for sign in (1.0, -1.0):  # the outline turned by +yaw and by -yaw
            u = px * c + py * s * sign
            v = -px * s * sign + py * c
            ok &= (np.abs(u) + hx * c + hy * s <= a + 1e-9) & (np.abs(v) + hx * s + hy * c <= b + 1e-9)
        out.append(np.nonzero(ok)[0])
    keep = np.union1d(out[0], out[1])
    pts = np.stack([px[keep], py[keep]], axis=1)
    which = np.stack([np.isin(keep, out[0]), np.isin(keep, out[1])], axis=1)
    pts.setflags(write=False)
    which.setflags(write=False)
    return pts, which


def free_spots(floor: Floor, obstacles: Sequence[Box], footprint: tuple[float, float], *,
               max_grip_m: float = MAX_GRIP_M, step: float = SPOT_STEP_M, limit: int | None = None) -> list[Spot]:
    """Centres where an object of ``footprint`` (long, short) and the fingers fit on ``floor``.

    Ordered by x, then y (long side along x first at each point); at most ``limit`` spots.
    """
    need = clearance(footprint, max_grip_m)
    key = (round(floor.box_sx, 6), round(floor.box_sy, 6), round(floor.half_long, 6), round(floor.half_short, 6),
           round(floor.yaw_rad, 6))
    pts, which = _floor_candidates(key, (round(need[0], 6), round(need[1], 6)), step)
    if len(pts) == 0:
        return []
    ok = which.copy()
    if obstacles:
        ob = np.array([(o.cx - floor.cx, o.cy - floor.cy, o.sx / 2.0, o.sy / 2.0) for o in obstacles])
        for k, (hx, hy) in enumerate(((need[0] / 2.0, need[1] / 2.0), (need[1] / 2.0, need[0] / 2.0))):
            hit = ((np.abs(pts[:, None, 0] - ob[None, :, 0]) < hx + ob[None, :, 2] - 1e-9)
                   & (np.abs(pts[:, None, 1] - ob[None, :, 1]) < hy + ob[None, :, 3] - 1e-9)).any(axis=1)
            ok[:, k] &= ~hit
    out: list[Spot] = []
    for i, k in zip(*np.nonzero(ok), strict=True):
        out.append(Spot(floor.cx + float(pts[i, 0]), floor.cy + float(pts[i, 1]), bool(k == 0)))
        if limit is not None and len(out) >= limit:
            break
    return out


def has_room(floor: Floor, obstacles: Sequence[Box], footprint: tuple[float, float], *,
             max_grip_m: float = MAX_GRIP_M, step: float = SPOT_STEP_M) -> bool:
    return bool(free_spots(floor, obstacles, footprint, max_grip_m=max_grip_m, step=step, limit=1))


def overlaps(a: Box, b: Box) -> bool:
    """Do two boxes overlap (touching does not count)?"""
    return abs(a.cx - b.cx) < (a.sx + b.sx) / 2.0 and abs(a.cy - b.cy) < (a.sy + b.sy) / 2.0


def typical_footprint(footprints: Sequence[tuple[float, float]]) -> tuple[float, float] | None:
    """The lower median footprint by area (deterministic; ties by sides): the scene's typical object."""
    if not footprints:
        return None
    ranked = sorted(((max(f), min(f)) for f in footprints), key=lambda f: (f[0] * f[1], f))
    return ranked[(len(ranked) - 1) // 2]


def has_room_turned(center_xy: tuple[float, float], tray_footprint: tuple[float, float], yaw_rad: float,
                    obstacles: Sequence[Box], footprint: tuple[float, float], *, max_grip_m: float = MAX_GRIP_M,
                    step: float = SPOT_STEP_M, wall_m: float = TRAY_WALL_M) -> bool:
    """:func:`has_room` for a tray whose turn is *known* (perception's ``footprint_yaw_rad``).

    The search runs in the tray's own frame, with the object squared to the tray as the executor
    places it, instead of requiring a spot valid under both readings of an unknown turn (which leaves
    almost no floor for a tray turned near 45°). Obstacle boxes are turned into that frame by their
    enclosing rectangle, which still contains the obstacle.
    """
    long_m, short_m = max(tray_footprint), min(tray_footprint)
    floor = Floor(0.0, 0.0, long_m, short_m, max(long_m / 2.0 - wall_m, 0.0), max(short_m / 2.0 - wall_m, 0.0), 0.0)
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    local = []
    for o in obstacles:
        dx, dy = o.cx - center_xy[0], o.cy - center_xy[1]
        u, v = dx * c + dy * s, -dx * s + dy * c
        local.append(Box(u, v, o.sx * abs(c) + o.sy * abs(s), o.sx * abs(s) + o.sy * abs(c)))
    return has_room(floor, local, footprint, max_grip_m=max_grip_m, step=step)


def room_in_tray(tray: placing.Tray, floor_z: float, others: Sequence[placing.Solid], footprint: tuple[float, float],
                 height_m: float | None, *, wall_m: float = TRAY_WALL_M) -> bool:
    """Would execution find a spot in ``tray`` for an object of ``footprint`` (long, short) and height?

    ``others`` are the obstacles around: the tray's own walls (see :func:`tray_obstacles`) and every
    object near it. Without a height the fingertips are taken to reach the floor (every obstacle counts).
    """
    return all(tray_spot(tray, floor_z, others, footprint, height_m, grip, wall_m=wall_m) is not None
               for grip in grips(footprint))


def tray_spot(tray: placing.Tray, floor_z: float, others: Sequence[placing.Solid], footprint: tuple[float, float],
              height_m: float | None, grip: tuple[float, float], *, wall_m: float = TRAY_WALL_M) -> placing.Placed | None:
    """Where execution's tray search puts an object of ``footprint`` (long, short) and height, held by
    ``grip`` (one of :func:`grips`), released :data:`~plantorv.geometry.placing.TRAY_DROP_M` above the floor."""
    long_m, short_m = max(footprint), min(footprint)
    bottom = floor_z + placing.TRAY_DROP_M
    tip = bottom + height_m - placing.finger_depth(height_m) if height_m else -math.inf
    across, offset = grip
    return placing.tray_search(tray, placing.Held(long_m, short_m, False, across, offset, bottom, tip), others,
                               tray.yaw_rad, wall_m=wall_m)


def grips(footprint: tuple[float, float]) -> list[tuple[float, float]]:
    """(extent across the fingers, tool yaw minus object yaw) of every grasp execution may have taken.

    Across the short side always; a near-square object (``yaw_period`` < 180°) across its long side too,
    which ``choose_grasp`` picks when that turns the wrist less or the short faces are blocked on the table.
    """
    long_m, short_m = max(footprint), min(footprint)
    out = [(short_m, 0.0)]
    if short_m > 0 and long_m / short_m <= placing.ELONGATED_RATIO and long_m <= placing.GRIPPER_MAX_WIDTH_M - placing.MIN_GRIP_MARGIN_M:
        out.append((long_m, math.pi / 2))
    return out


def tray_obstacles(tray: placing.Tray, floor_z: float, rim_z: float, wall_m: float = TRAY_WALL_M) -> list[placing.Box]:
    """A tray's four walls up to its rim, and its floor, as obstacles."""
    walls, floor = placing.tray_walls(tray, wall_m)
    return [*(placing.Box(w, rim_z) for w in walls), placing.Box(floor, floor_z)]


def object_solid(o: SceneObject, kind: str) -> placing.Box | None:
    """An object's outline (:func:`object_outline`) and top height, base frame; None without a position."""
    if o.position_base_m is None or o.size_m is None:
        return None
    (x, y, z), (sx, sy, sz) = o.position_base_m, o.size_m
    return placing.Box(object_outline((x, y), (sx, sy), o.footprint_m, o.footprint_yaw_rad, kind == "cylinder"),
                       z + sz / 2.0)


def object_outline(center_xy: tuple[float, float], size_xy: tuple[float, float], footprint: tuple[float, float] | None,
                   yaw_rad: float | None, cylinder: bool) -> Footprint:
    """An object's outline in the table plane: its turned footprint when known, else its box (which contains it)."""
    if cylinder:
        r = max(footprint if footprint is not None else size_xy) / 2.0
        return Footprint(center_xy[0], center_xy[1], r, r, 0.0, True)
    if footprint is not None and yaw_rad is not None:
        return Footprint(center_xy[0], center_xy[1], max(footprint) / 2.0, min(footprint) / 2.0, yaw_rad, False)
    return Footprint(center_xy[0], center_xy[1], size_xy[0] / 2.0, size_xy[1] / 2.0, 0.0, False)
