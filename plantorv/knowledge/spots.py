"""Free spots on a tray's floor: is there room for one more object and the 2F-85's fingers?

One model of a tray's room, execution's own: :func:`room_in_tray` runs
:func:`plantorv.geometry.placing.tray_search` (same candidate cells, same object and finger clearances,
same tool yaws) on the scene's outlines — the tray's walls and every object near it as its turned
footprint rectangle with its top height. The object to add is gripped across its short side, a
near-square one across either side (execution decides at pick time), and released
:data:`~plantorv.geometry.placing.TRAY_DROP_M` above the floor, so its fingertips clear whatever is
lower than them. Room here means execution finds a spot, and no room that it finds none.

**A tray whose turn is unknown** (a box only, e.g. a hand-written scene): the box does not tell a turn by
+yaw from one by -yaw, so the tray is searched on the floor it has under *both* readings — the largest
rectangle square to the box that lies on the floor (outline minus
:data:`~plantorv.geometry.placing.TRAY_WALL_M`) either way (:func:`unturned_tray`). A rectangle square to
the box lies inside the outline turned by +yaw exactly when it lies inside the one turned by -yaw (the
two are mirror images across the box's axis), so one search covers both. A tray turned near 45° keeps
little floor that way; perception measures the turn (``footprint_yaw_rad``), and then the whole floor counts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from plantorv.geometry import placing
from plantorv.geometry.footprint import Footprint
from plantorv.geometry.grasping import ROUND_RATIO
from plantorv.geometry.placing import TRAY_WALL_M
from plantorv.model.scene import SceneObject

# The widest side the gripper can close across: the 2F-85's stroke less the graspable margin.
MAX_GRIP_M = round(placing.GRIPPER_MAX_WIDTH_M - placing.GRASPABLE_MARGIN_M, 6)
# Resolution of the tray-yaw estimate from a box, and of the inscribed-floor search.
YAW_STEP_DEG = 0.5
_FLOOR_STEPS = 400


def yaw_from_box(long_m: float, short_m: float, sx: float, sy: float) -> float:
    """The yaw in [0, 90°] of the long side whose turned rectangle's box best matches (sx, sy)."""
    n = int(round(90.0 / YAW_STEP_DEG))
    yaws = np.radians(np.arange(n + 1) * YAW_STEP_DEG)
    c, s = np.cos(yaws), np.sin(yaws)
    err = (long_m * c + short_m * s - sx) ** 2 + (long_m * s + short_m * c - sy) ** 2
    return float(yaws[int(np.argmin(err))])  # argmin: the first (smallest yaw) on ties


def unturned_tray(center_xy: tuple[float, float], size_xy: tuple[float, float],
                  footprint: tuple[float, float] | None = None, wall_m: float = TRAY_WALL_M) -> placing.Tray:
    """A tray of box ``size_xy`` at ``center_xy`` and, if known, footprint (long, short), as a tray square to
    its box whose floor is the largest rectangle on the real floor under either reading of its turn."""
    sx, sy = float(size_xy[0]), float(size_xy[1])
    if footprint is None:  # no outline known: the box is the outline
        return _square_tray(center_xy, sx / 2.0, sy / 2.0)
    long_m, short_m = max(footprint), min(footprint)
    yaw = yaw_from_box(long_m, short_m, sx, sy)
    a, b = max(long_m / 2.0 - wall_m, 0.0), max(short_m / 2.0 - wall_m, 0.0)  # the floor's half-sides
    c, s = math.cos(yaw), math.sin(yaw)
    # Half-sides (u along x, v along y) of a centred rectangle inside the floor turned by yaw: u c + v s <= a
    # and u s + v c <= b (its corners, by symmetry). The largest by area, on a fine sweep of u.
    u_max = min(a / c if c > 1e-9 else math.inf, b / s if s > 1e-9 else math.inf)
    u = np.linspace(0.0, u_max, _FLOOR_STEPS + 1)
    unbounded = np.full_like(u, np.inf)
    v_long = (a - u * c) / s if s > 1e-9 else unbounded  # the long side's constraint binds v only when turned
    v_short = (b - u * s) / c if c > 1e-9 else unbounded
    v = np.maximum(np.minimum(v_long, v_short), 0.0)
    k = int(np.argmax(u * v))
    return _square_tray(center_xy, float(u[k]) + wall_m, float(v[k]) + wall_m)


def _square_tray(center_xy: tuple[float, float], half_x: float, half_y: float) -> placing.Tray:
    if half_x >= half_y:
        return placing.Tray(float(center_xy[0]), float(center_xy[1]), 2.0 * half_x, 2.0 * half_y, 0.0)
    return placing.Tray(float(center_xy[0]), float(center_xy[1]), 2.0 * half_y, 2.0 * half_x, math.pi / 2.0)


def typical_footprint(footprints: Sequence[tuple[float, float]]) -> tuple[float, float] | None:
    """The lower median footprint by area (deterministic; ties by sides): the scene's typical object."""
    if not footprints:
        return None
    ranked = sorted(((max(f), min(f)) for f in footprints), key=lambda f: (f[0] * f[1], f))
    return ranked[(len(ranked) - 1) // 2]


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
    sides = footprint if footprint is not None else size_xy
    if cylinder and max(sides) <= ROUND_RATIO * min(sides):  # far from round: its rectangle (grasping.pose_footprint)
        r = max(sides) / 2.0
        return Footprint(center_xy[0], center_xy[1], r, r, 0.0, True)
    if footprint is not None and yaw_rad is not None:
        return Footprint(center_xy[0], center_xy[1], max(footprint) / 2.0, min(footprint) / 2.0, yaw_rad, False)
    return Footprint(center_xy[0], center_xy[1], size_xy[0] / 2.0, size_xy[1] / 2.0, 0.0, False)
