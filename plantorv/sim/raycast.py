"""Vectorised ray casting of :class:`Primitives` through a (distorted) pinhole camera.

Every pixel's ray is ``o + t·d`` with ``d`` the camera-frame direction (x, y, 1) rotated into the base
frame, so the hit parameter ``t`` *is* the axial depth (camera z). Ray directions come from
:meth:`CameraIntrinsics.pixel_to_normalized` (undistortion run to convergence) and are cached per camera.
Each primitive is only tested against the pixels inside its projected bounding rectangle, which keeps a
full-HD frame with tens of primitives well under a second.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from plantorv.io.tablecache import cached_arrays
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.transform import Transform
from plantorv.sim import geometry as g

_T_MIN = 1e-4  # metres: ignore hits this close to the optical centre


@lru_cache(maxsize=8)
def camera_rays(cam: CameraIntrinsics) -> np.ndarray:
    """(H, W, 3) camera-frame ray directions (x, y, 1); NaN where the lens model has no valid inverse.
    Kept on disk per camera too (:mod:`plantorv.io.tablecache`, at full precision: renders do not change)."""

    def compute() -> dict[str, np.ndarray]:
        xy = cam.pixel_to_normalized(cam.pixel_grid()).reshape(cam.height, cam.width, 2)
        return {"x": np.ascontiguousarray(xy[..., 0]), "y": np.ascontiguousarray(xy[..., 1])}

    t = cached_arrays("simrays", cam.model_dump_json(), ("x", "y"), (cam.height, cam.width), compute)
    rays = np.stack([t["x"], t["y"], np.ones((cam.height, cam.width))], axis=-1).astype(np.float64)
    rays[~np.isfinite(rays).all(axis=2)] = np.nan
    rays.setflags(write=False)
    return rays


@dataclass
class Hits:
    """Per-pixel nearest hit: axial depth (inf = none), owner index, unit normal, base-frame point."""

    t: np.ndarray  # (H, W) float64
    owner: np.ndarray  # (H, W) int32
    normal: np.ndarray  # (H, W, 3) float32
    origin: np.ndarray  # (3,)
    dirs: np.ndarray  # (H, W, 3) base-frame directions

    _points: np.ndarray | None = None

    def points(self) -> np.ndarray:
        """(H, W, 3) base-frame hit points (inf/NaN where nothing was hit); computed once."""
        if self._points is None:
            with np.errstate(invalid="ignore"):
                self._points = self.origin + self.t[..., None] * self.dirs
        return self._points


def pixel_bounds(pts: np.ndarray, cam: CameraIntrinsics, t_cam_base: Transform) -> tuple[slice, slice] | None:
    """Pixel rectangle (rows, cols) that covers the projection of ``pts``; None if off-image."""
    pc = t_cam_base.apply(pts)
    if np.any(pc[:, 2] < 0.02):  # something at or behind the camera plane: test the whole image
        return slice(0, cam.height), slice(0, cam.width)
    uv = cam.project(pc)
    if not np.all(np.isfinite(uv)):
        return slice(0, cam.height), slice(0, cam.width)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    pad = 3.0 + 0.03 * (hi - lo)  # the sampled edges bound a convex solid up to curvature between samples
    u0, v0 = np.floor(lo - pad).astype(int)
    u1, v1 = np.ceil(hi + pad).astype(int) + 1
    u0, v0, u1, v1 = max(u0, 0), max(v0, 0), min(u1, cam.width), min(v1, cam.height)
    if u0 >= u1 or v0 >= v1:
        return None
    return slice(v0, v1), slice(u0, u1)


def cast(prims: g.Primitives, cam: CameraIntrinsics, t_base_cam: Transform) -> Hits:
    """Nearest hit of every pixel ray of ``cam`` placed at ``t_base_cam``."""
    rays = camera_rays(cam)
    r, o = t_base_cam.R, t_base_cam.t
    dirs = rays @ r.T
    gt, gown, gnorm = ground_hits(cam, t_base_cam)
    t, owner, normal = gt.copy(), gown.copy(), gnorm.copy()
    t_cam_base = t_base_cam.inverse()
    for i in range(prims.box_owner.size):
        c, rot, half = prims.box_center[i], prims.box_rot[i], prims.box_half[i]
        sl = pixel_bounds(g.box_outline_points(c, rot, half), cam, t_cam_base)
        if sl is not None:
            _cast_box(o, dirs[sl], c, rot, half, int(prims.box_owner[i]), t[sl], owner[sl], normal[sl])
    for i in range(prims.cyl_owner.size):
        b, rad, hgt = prims.cyl_bottom[i], float(prims.cyl_radius[i]), float(prims.cyl_height[i])
        sl = pixel_bounds(g.cylinder_outline_points(b, rad, hgt), cam, t_cam_base)
        if sl is not None:
            _cast_cylinder(o, dirs[sl], b, rad, hgt, int(prims.cyl_owner[i]), t[sl], owner[sl], normal[sl])
    return Hits(t=t, owner=owner, normal=normal, origin=o, dirs=dirs)


@lru_cache(maxsize=4)
def ground_hits(cam: CameraIntrinsics, t_base_cam: Transform) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Table/floor hits of an empty scene (t, owner, normal), cached per camera pose: the fixed scene
    costs nothing when the same camera renders many worlds."""
    o = t_base_cam.t
    dirs = camera_rays(cam) @ t_base_cam.R.T
    t = np.full((cam.height, cam.width), np.inf)
    owner = np.full((cam.height, cam.width), g.OWNER_NONE, dtype=np.int32)
    normal = np.zeros((cam.height, cam.width, 3), dtype=np.float32)
    _cast_ground(o, dirs, t, owner, normal)
    for a in (t, owner, normal):
        a.setflags(write=False)
    return t, owner, normal


def _cast_ground(o: np.ndarray, d: np.ndarray, t: np.ndarray, owner: np.ndarray, normal: np.ndarray) -> None:
    dz = d[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        tt = np.where(dz < 0, -o[2] / dz, np.inf)
        px, py = o[0] + tt * d[..., 0], o[1] + tt * d[..., 1]
        on_table = (tt > _T_MIN) & (px >= g.TABLE_X[0]) & (px <= g.TABLE_X[1]) & (py >= g.TABLE_Y[0]) & (py <= g.TABLE_Y[1])
        tf = np.where(dz < 0, (g.FLOOR_Z - o[2]) / dz, np.inf)
    t[...] = np.where(on_table, tt, np.where(tf > _T_MIN, tf, np.inf))
    owner[...] = np.where(on_table, g.OWNER_TABLE, np.where(np.isfinite(t), g.OWNER_FLOOR, g.OWNER_NONE))
    normal[..., 2] = np.where(np.isfinite(t), 1.0, 0.0)


def _cast_box(o: np.ndarray, d: np.ndarray, c: np.ndarray, rot: np.ndarray, half: np.ndarray, who: int,
              t: np.ndarray, owner: np.ndarray, normal: np.ndarray) -> None:
    """Slab test against one oriented box; updates the z-buffer views in place."""
    ol = rot.T @ (o - c)
    dl = d @ rot  # rows of d rotated into the box frame
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dl
        t1 = (-half - ol) * inv
        t2 = (half - ol) * inv
    tn = np.fmin(t1, t2)  # fmin: a ray parallel to a slab gives ±inf, not NaN, unless on its boundary
    tf = np.fmax(t1, t2)
    tmin = tn.max(axis=-1)
    tmax = tf.min(axis=-1)
    hit = (tmax >= tmin) & (tmin > _T_MIN) & (tmin < t)
    if not hit.any():
        return
    axis = tn.argmax(axis=-1)[hit]
    dl_hit = dl[hit]
    nl = np.zeros((axis.size, 3))
    nl[np.arange(axis.size), axis] = -np.sign(dl_hit[np.arange(axis.size), axis])
    t[hit] = tmin[hit]
    owner[hit] = who
    normal[hit] = (nl @ rot.T).astype(np.float32)


def _cast_cylinder(o: np.ndarray, d: np.ndarray, bottom: np.ndarray, radius: float, height: float, who: int,
                   t: np.ndarray, owner: np.ndarray, normal: np.ndarray) -> None:
    """Upright cylinder: the side analytically (quadratic in xy) and the top cap."""
    ox, oy = o[0] - bottom[0], o[1] - bottom[1]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    z0, z1 = bottom[2], bottom[2] + height
    with np.errstate(divide="ignore", invalid="ignore"):
        a = dx * dx + dy * dy
        b = 2.0 * (ox * dx + oy * dy)
        cc = ox * ox + oy * oy - radius * radius
        disc = b * b - 4.0 * a * cc
        ts = (-b - np.sqrt(disc)) / (2.0 * a)
        zs = o[2] + ts * dz
        side = (disc >= 0) & (ts > _T_MIN) & (zs >= z0) & (zs <= z1)
        tt = (z1 - o[2]) / dz
        qx, qy = ox + tt * dx, oy + tt * dy
        cap = (tt > _T_MIN) & (qx * qx + qy * qy <= radius * radius)
    tc = np.where(side, ts, np.inf)
    use_cap = cap & (tt < tc)
    tc = np.where(use_cap, tt, tc)
    hit = tc < t
    if not hit.any():
        return
    t[hit] = tc[hit]
    owner[hit] = who
    n = np.zeros(d.shape, dtype=np.float32)
    n[..., 0] = (ox + tc * dx) / radius
    n[..., 1] = (oy + tc * dy) / radius
    n[use_cap] = (0.0, 0.0, 1.0)
    normal[hit] = n[hit]
