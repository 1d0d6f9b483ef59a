"""ArUco stickers (DICT_6X6_250) on object top faces and on the table, for the ArUco render.

Each sticker is the marker (6×6 bits plus a one-bit black border, ``marker_side_m`` wide) on a white
square one module wider on every side, so a marker on a black object still has the light quiet zone
a detector needs. The marker frame follows OpenCV's convention: x to the image right of the marker,
y up, z out of the face; it coincides with the object's frame (yaw about base z) moved to the top face.
Stickers are supersampled (``ss``×``ss`` rays per pixel) so a 3 cm marker a metre away stays readable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from plantorv.model.camera import CameraIntrinsics
from plantorv.model.transform import Transform
from plantorv.sim import geometry as g
from plantorv.sim.objects import SimObject
from plantorv.sim.raycast import Hits, pixel_bounds
from plantorv.sim.world import World

DICTIONARY = "DICT_6X6_250"
WORLD_MARKER_ID = 1
BASE_MARKER_ID = 2
FIRST_OBJECT_MARKER_ID = 4
DEFAULT_MARKER_SIDE_M = 0.03
WORLD_MARKER_XY = (0.66, -0.34)  # flat on the table, clear of the reach band, seen by the default camera
BASE_MARKER_XY = (0.0, -0.13)  # beside the robot base
_MODULES = 8  # 6 data bits + 2 border bits
_STICKER_MODULES = _MODULES + 2
WHITE, BLACK = 0.90, 0.035


@dataclass(frozen=True)
class MarkerSpec:
    id: int
    owner: int  # object index in world.placed, or geometry.OWNER_TABLE
    center: tuple[float, float, float]  # base frame, on the surface
    yaw: float
    side_m: float  # black square
    object_id: str | None = None
    name: str | None = None

    @property
    def sticker_m(self) -> float:
        return self.side_m * _STICKER_MODULES / _MODULES

    def pose(self) -> Transform:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Transform.from_rt(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array(self.center))

    def corners_base(self) -> np.ndarray:
        """Black-square corners in OpenCV detector order (top-left, top-right, bottom-right, bottom-left)."""
        h = self.side_m / 2
        local = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        return self.pose().apply(local)


def fitted_side(o: SimObject, side_m: float) -> float:
    """The scene's marker side, shrunk if the sticker would not fit on the object's top face."""
    if o.shape == "cylinder":
        face = o.size_m[0] / math.sqrt(2.0)
    elif o.shape == "tray":
        face = min(o.size_m[0], o.size_m[1]) - 2 * o.wall_m
    else:
        face = min(o.size_m[0], o.size_m[1])
    return min(side_m, 0.95 * face * _MODULES / _STICKER_MODULES)


def marker_specs(world: World, side_m: float = DEFAULT_MARKER_SIDE_M) -> list[MarkerSpec]:
    """World and base markers, then one per standing object (ids from 4, in object order)."""
    out = [
        MarkerSpec(WORLD_MARKER_ID, g.OWNER_TABLE, (*WORLD_MARKER_XY, 0.0), 0.0, side_m, None, "world"),
        MarkerSpec(BASE_MARKER_ID, g.OWNER_TABLE, (*BASE_MARKER_XY, 0.0), 0.0, side_m, None, "robot base"),
    ]
    ids = {o.id: FIRST_OBJECT_MARKER_ID + k for k, o in enumerate(world.objects)}
    for i, o in enumerate(world.placed):
        mid = ids[o.id]
        if mid >= 250:
            break  # the dictionary has 250 markers
        c = o.top_center()
        out.append(MarkerSpec(mid, i, (float(c[0]), float(c[1]), float(c[2])), o.yaw, fitted_side(o, side_m), o.id, o.name))
    return out


def object_marker_ids(world: World) -> dict[str, int]:
    return {o.id: FIRST_OBJECT_MARKER_ID + k for k, o in enumerate(world.objects) if FIRST_OBJECT_MARKER_ID + k < 250}


@lru_cache(maxsize=256)
def marker_bits(marker_id: int) -> np.ndarray:
    """8×8 array, 1 = white module, including the black border."""
    import cv2

    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
    img = cv2.aruco.generateImageMarker(d, marker_id, _MODULES, borderBits=1)
    bits = (np.asarray(img) > 127).astype(np.float64)
    bits.setflags(write=False)
    return bits


def _sticker_albedo(spec: MarkerSpec, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Grey albedo at marker-frame coordinates (a right, b up); NaN off the sticker."""
    s = spec.sticker_m
    m = s / _STICKER_MODULES
    col = np.floor((a + s / 2) / m).astype(int)
    row = np.floor((s / 2 - b) / m).astype(int)
    inside = (col >= 0) & (col < _STICKER_MODULES) & (row >= 0) & (row < _STICKER_MODULES)
    bits = marker_bits(spec.id)
    out = np.full(a.shape, np.nan)
    margin = inside & ((col == 0) | (row == 0) | (col == _STICKER_MODULES - 1) | (row == _STICKER_MODULES - 1))
    out[margin] = WHITE
    core = inside & ~margin
    out[core] = np.where(bits[row[core] - 1, col[core] - 1] > 0, WHITE, BLACK)
    return out


def paint_markers(albedo: np.ndarray, hits: Hits, cam: CameraIntrinsics, t_base_cam: Transform,
                  specs: list[MarkerSpec], ss: int = 4) -> None:
    """Blend supersampled sticker albedo into ``albedo`` (H, W, 3) where the sticker face is visible."""
    t_cam_base = t_base_cam.inverse()
    pts = hits.points()
    r, o = t_base_cam.R, t_base_cam.t
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    grid_u, grid_v = np.meshgrid(offs, offs)
    du, dv = grid_u.ravel(), grid_v.ravel()
    for spec in specs:
        half = spec.sticker_m / 2
        corners = spec.pose().apply(np.array([[x, y, 0.0] for x in (-half, half) for y in (-half, half)]))
        sl = pixel_bounds(corners, cam, t_cam_base)
        if sl is None:
            continue
        sub_owner = hits.owner[sl]
        face = (sub_owner == spec.owner) & (hits.normal[sl][..., 2] > 0.9) & (np.abs(pts[sl][..., 2] - spec.center[2]) < 1e-4)
        vv, uu = np.nonzero(face)
        if vv.size == 0:
            continue
        vv, uu = vv + sl[0].start, uu + sl[1].start
        uv = np.stack([(uu[:, None] + du[None, :]).ravel(), (vv[:, None] + dv[None, :]).ravel()], axis=1)
        xy = cam.pixel_to_normalized(uv)
        d = r[:, 0] * xy[:, :1] + r[:, 1] * xy[:, 1:2] + r[:, 2]  # R @ (x, y, 1) per sample
        with np.errstate(divide="ignore", invalid="ignore"):
            tt = (spec.center[2] - o[2]) / d[:, 2]
        p = o + tt[:, None] * d
        # Into the marker frame (a yaw about z): cheaper than a general transform on many points.
        c, s = np.cos(spec.yaw), np.sin(spec.yaw)
        dx, dy = p[:, 0] - spec.center[0], p[:, 1] - spec.center[1]
        val = np.reshape(_sticker_albedo(spec, c * dx + s * dy, -s * dx + c * dy), (vv.size, ss * ss))
        base = albedo[vv, uu]  # (n, 3)
        covered = np.isfinite(val)
        frac = covered.mean(axis=1)
        grey = np.where(covered, val, 0.0).sum(axis=1) / np.maximum(covered.sum(axis=1), 1)
        touched = frac > 0
        mixed = base * (1 - frac)[:, None] + (grey * frac)[:, None]
        albedo[vv[touched], uu[touched]] = mixed[touched]
