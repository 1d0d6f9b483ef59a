"""Turn a world into ray-castable primitives: oriented boxes and upright cylinders, plus the fixed scene.

A tray becomes five boxes (floor and four walls); every primitive remembers the index of the object it
belongs to (its *owner*), so a ray hit gives the instance mask for free. Negative owners are the
fixed scene: the table top, the floor below it, the robot base, and "nothing" (no hit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plantorv.sim.objects import SimObject
from plantorv.sim.world import TABLE_X, TABLE_Y, World  # noqa: F401 - re-exported for the ray caster

OWNER_NONE = -1
OWNER_TABLE = -2
OWNER_FLOOR = -3
OWNER_ROBOT = -4

# The fixed scene, base frame. The table is generous so the camera sees table, not floor, around the
# workspace; the UR3 base is a 128 mm cylinder at the origin.
FLOOR_Z = -0.74
ROBOT_BASE_RADIUS_M = 0.064
ROBOT_BASE_HEIGHT_M = 0.09
TABLE_ALBEDO = (0.74, 0.62, 0.47)  # light oak: no palette colour is this beige
FLOOR_ALBEDO = (0.22, 0.22, 0.24)
ROBOT_ALBEDO = (0.55, 0.57, 0.60)


@dataclass(frozen=True)
class Primitives:
    """Flat arrays of every primitive, in the base frame."""

    box_center: np.ndarray  # (B, 3)
    box_rot: np.ndarray  # (B, 3, 3) local → base
    box_half: np.ndarray  # (B, 3)
    box_owner: np.ndarray  # (B,)
    cyl_bottom: np.ndarray  # (C, 3) centre of the bottom face
    cyl_radius: np.ndarray  # (C,)
    cyl_height: np.ndarray  # (C,)
    cyl_owner: np.ndarray  # (C,)
    albedo: np.ndarray  # (N, 3) per object index

    def bounds(self) -> tuple[np.ndarray | None, np.ndarray | None]:
        """Axis-aligned (min, max) corners around every primitive, or (None, None) when there are none."""
        pts = [box_outline_points(c, r, h, per_edge=2) for c, r, h in zip(self.box_center, self.box_rot, self.box_half, strict=True)]
        pts += [cylinder_outline_points(b, r / np.cos(np.pi / 12), h, n=12)
                for b, r, h in zip(self.cyl_bottom, self.cyl_radius, self.cyl_height, strict=True)]
        if not pts:
            return None, None
        allp = np.vstack(pts)
        return allp.min(axis=0), allp.max(axis=0)

    def owner_albedo(self, owner: np.ndarray) -> np.ndarray:
        """Albedo per pixel for object owners (fixed-scene owners get the robot colour; callers overwrite)."""
        lut = np.vstack([self.albedo, np.array(ROBOT_ALBEDO)[None, :]]) if self.albedo.size else np.array([ROBOT_ALBEDO])
        idx = np.where(owner >= 0, owner, lut.shape[0] - 1)
        return lut[idx]


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def object_boxes(o: SimObject) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(centre, rotation, half extents) of the boxes making up a box-like object or a tray."""
    r = _rot_z(o.yaw)
    sx, sy, sz = o.size_m
    base = np.array([o.x, o.y, o.z])
    if o.shape == "box":
        return [(base + np.array([0.0, 0.0, sz / 2]), r, np.array([sx / 2, sy / 2, sz / 2]))]
    w = o.wall_m
    parts = [
        ((0.0, 0.0, w / 2), (sx / 2, sy / 2, w / 2)),  # floor
        ((0.0, sy / 2 - w / 2, sz / 2), (sx / 2, w / 2, sz / 2)),  # long walls
        ((0.0, -sy / 2 + w / 2, sz / 2), (sx / 2, w / 2, sz / 2)),
        ((sx / 2 - w / 2, 0.0, sz / 2), (w / 2, sy / 2 - w, sz / 2)),  # short walls, between the long ones
        ((-sx / 2 + w / 2, 0.0, sz / 2), (w / 2, sy / 2 - w, sz / 2)),
    ]
    return [(base + r @ np.array(off), r, np.array(half)) for off, half in parts]


def build_primitives(world: World, robot_base: bool = True) -> Primitives:
    """Primitives of every standing object (held ones are in the gripper, out of view)."""
    objs = world.placed
    bc, br, bh, bo = [], [], [], []
    cb, cr, ch, co = [], [], [], []
    for i, o in enumerate(objs):
        if o.shape == "cylinder":
            cb.append([o.x, o.y, o.z])
            cr.append(o.radius)
            ch.append(o.height)
            co.append(i)
            continue
        for c, r, h in object_boxes(o):
            bc.append(c)
            br.append(r)
            bh.append(h)
            bo.append(i)
    if robot_base:
        cb.append([0.0, 0.0, 0.0])
        cr.append(ROBOT_BASE_RADIUS_M)
        ch.append(ROBOT_BASE_HEIGHT_M)
        co.append(OWNER_ROBOT)
    return Primitives(
        box_center=np.array(bc, float).reshape(-1, 3),
        box_rot=np.array(br, float).reshape(-1, 3, 3),
        box_half=np.array(bh, float).reshape(-1, 3),
        box_owner=np.array(bo, int),
        cyl_bottom=np.array(cb, float).reshape(-1, 3),
        cyl_radius=np.array(cr, float),
        cyl_height=np.array(ch, float),
        cyl_owner=np.array(co, int),
        albedo=np.array([o.rgb for o in objs], float).reshape(-1, 3),
    )


def box_outline_points(center: np.ndarray, rot: np.ndarray, half: np.ndarray, per_edge: int = 6) -> np.ndarray:
    """Points along the 12 edges of a box: their projection bounds its image even under lens distortion."""
    s = np.linspace(-1.0, 1.0, per_edge)
    pts = []
    for axis in range(3):
        others = [a for a in range(3) if a != axis]
        for sa in (-1.0, 1.0):
            for sb in (-1.0, 1.0):
                p = np.zeros((per_edge, 3))
                p[:, axis] = s
                p[:, others[0]] = sa
                p[:, others[1]] = sb
                pts.append(p)
    local = np.vstack(pts) * half
    return np.asarray(local @ rot.T + center)


def cylinder_outline_points(bottom: np.ndarray, radius: float, height: float, n: int = 24) -> np.ndarray:
    a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)], axis=1)
    top = ring + np.array([0.0, 0.0, height])
    return np.vstack([ring, top]) + bottom
