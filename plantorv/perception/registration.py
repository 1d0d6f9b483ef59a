"""Depth-to-colour registration: the depth image re-rendered in the colour camera, at full colour size.

Steps, all vectorised over the depth pixels:

1. every depth pixel's undistorted ray (rational model inverted by
   :meth:`CameraIntrinsics.pixel_to_normalized`, iterated to convergence) — computed once per depth camera
   and cached, together with the local ray spacing used for the footprint below;
2. back-projection ``p_d = z · ray``, then ``p_c = T_color_depth · p_d``;
3. projection with the colour intrinsics and distortion;
4. **footprint splat with a z-buffer keeping the nearest**: a depth pixel is a small square on the surface;
   its image in the colour camera is about ``s_u × s_v`` colour pixels (``s ≈ f_c · Δray · z_d / z_c``,
   ≈2.2 for the Femto Mega at 1080p). Each point is written to every colour pixel whose centre falls inside
   its footprint (3×3 candidates, up to 7×7 at the lens periphery), and ``np.minimum.at`` keeps the nearest depth per pixel. This fills
   the gaps a single-pixel forward splat leaves (each depth pixel covers ~3×3 colour pixels) without
   nearest-neighbour upscaling and without bleeding a foreground edge by more than a fraction of a pixel.

Output: axial (colour-camera z) depth in metres as float32, NaN where no depth pixel lands, and the
colour-frame point cloud obtained by deprojecting each colour pixel (its own undistorted ray × its depth).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from plantorv.errors import InputError
from plantorv.io.tablecache import cached_arrays
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig

# Footprints slightly larger than the nominal pixel spacing close the cracks left by rounding.
FOOTPRINT_MARGIN = 1.1
# Largest footprint half-width handled, in colour pixels (a 7x7 block); wider ones are clipped.
MAX_REACH = 3


@dataclass(frozen=True, slots=True)
class RayGrid:
    """Undistorted rays (z = 1) of every pixel of one camera, float32, plus their local spacing."""

    x: np.ndarray  # (H, W)
    y: np.ndarray  # (H, W)
    dx: np.ndarray  # (H, W) |∂x/∂u|: normalised-coordinate width of one pixel
    dy: np.ndarray  # (H, W) |∂y/∂v|


@lru_cache(maxsize=8)
def ray_grid(camera: CameraIntrinsics) -> RayGrid:
    """Cached per camera, in memory and on disk (:mod:`plantorv.io.tablecache`): the undistortion
    of a full grid is the expensive part of registration."""
    rays = cached_arrays("raygrid", camera.model_dump_json(), ("x", "y"), (camera.height, camera.width),
                         lambda: _undistorted_rays(camera))
    x, y = rays["x"], rays["y"]
    # Pixels outside the lens model's valid field come back NaN and stay invalid.
    dx = np.abs(np.gradient(x, axis=1)) if camera.width > 1 else np.full_like(x, 1.0 / camera.fx)
    dy = np.abs(np.gradient(y, axis=0)) if camera.height > 1 else np.full_like(y, 1.0 / camera.fy)
    grid = RayGrid(*(np.ascontiguousarray(a, dtype=np.float32) for a in (x, y, dx, dy)))
    for a in (grid.x, grid.y, grid.dx, grid.dy):
        a.setflags(write=False)
    return grid


def _undistorted_rays(camera: CameraIntrinsics) -> dict[str, np.ndarray]:
    xy = camera.pixel_to_normalized(camera.pixel_grid()).reshape(camera.height, camera.width, 2)
    return {"x": np.ascontiguousarray(xy[..., 0], dtype=np.float32), "y": np.ascontiguousarray(xy[..., 1], dtype=np.float32)}


def deproject_image(depth_m: np.ndarray, camera: CameraIntrinsics) -> np.ndarray:
    """An (H, W) axial depth map in the image of ``camera`` → (H, W, 3) camera points (NaN invalid)."""
    g = ray_grid(camera)
    z = depth_m.astype(np.float32, copy=False)
    return np.stack([g.x * z, g.y * z, z], axis=-1)


def _project_colour(points: np.ndarray, color: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) colour-frame points → float32 pixel coordinates u, v (distortion applied)."""
    inv_z = 1.0 / points[:, 2]
    x = points[:, 0] * inv_z
    y = points[:, 1] * inv_z
    if color.has_distortion:
        k1, k2, p1, p2, k3, k4, k5, k6 = (np.float32(c) for c in color.coeffs8())
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xy2 = 2 * x * y
        xd = x * radial + p1 * xy2 + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + p2 * xy2
        x, y = xd, yd
    u = np.float32(color.fx) * x + np.float32(color.cx)
    v = np.float32(color.fy) * y + np.float32(color.cy)
    return u, v


def register_depth(depth_m: np.ndarray, rig: RGBDRig, *, footprint: bool = True) -> np.ndarray:
    """Depth in metres (NaN/≤0 invalid) at the depth-camera size → (H, W) float32 metres in the colour image.

    ``footprint=False`` writes each point to its nearest colour pixel only (the plain forward splat,
    kept for comparison and tests).
    """
    cam_d = rig.depth_camera
    color = rig.color
    if depth_m.shape != (cam_d.height, cam_d.width):
        raise InputError(
            f"depth image is {depth_m.shape[1]}x{depth_m.shape[0]} but the rig's depth camera is "
            f"{cam_d.width}x{cam_d.height}; use the rig the frame was taken with"
        )
    g = ray_grid(cam_d)
    z = np.asarray(depth_m, dtype=np.float32).ravel()
    valid = np.flatnonzero((z > 0) & np.isfinite(z) & np.isfinite(g.x.ravel()))
    out = np.full(color.height * color.width, np.inf, dtype=np.float32)
    if valid.size:
        zv = z[valid]
        rx = g.x.ravel()[valid]
        ry = g.y.ravel()[valid]
        r = rig.extrinsic.R.astype(np.float32)
        t = rig.extrinsic.t.astype(np.float32)
        pts = np.empty((valid.size, 3), dtype=np.float32)
        for i in range(3):  # p_c = R (z·ray) + t, one row at a time keeps memory small
            pts[:, i] = (r[i, 0] * rx + r[i, 1] * ry + r[i, 2]) * zv + t[i]
        zc = pts[:, 2]
        front = zc > 1e-6
        if not np.all(front):
            pts, zc, valid, zv = pts[front], zc[front], valid[front], zv[front]
        u, v = _project_colour(pts, color)
        if footprint:
            scale = zv / zc * np.float32(FOOTPRINT_MARGIN)
            half_u = 0.5 * np.float32(color.fx) * g.dx.ravel()[valid] * scale
            half_v = 0.5 * np.float32(color.fy) * g.dy.ravel()[valid] * scale
            _splat_footprint(out, u, v, zc, half_u, half_v, color.width, color.height)
        else:
            _splat_nearest(out, u, v, zc, color.width, color.height)
    out[np.isinf(out)] = np.nan
    return out.reshape(color.height, color.width)


def _splat_nearest(out: np.ndarray, u: np.ndarray, v: np.ndarray, z: np.ndarray, w: int, h: int) -> None:
    iu = np.rint(u).astype(np.int32)
    iv = np.rint(v).astype(np.int32)
    ok = (iu >= 0) & (iu < w) & (iv >= 0) & (iv < h)
    np.minimum.at(out, iv[ok] * w + iu[ok], z[ok])


def _splat_footprint(
    out: np.ndarray, u: np.ndarray, v: np.ndarray, z: np.ndarray,
    half_u: np.ndarray, half_v: np.ndarray, w: int, h: int,
) -> None:
    # Candidates are the pixels around the nearest one, up to MAX_REACH away; a candidate counts when its
    # centre lies inside the point's footprint [u ± half_u] x [v ± half_v]. The nearest pixel always
    # counts, so no point is lost. Writing into a padded buffer avoids per-candidate bounds checks.
    reach = int(min(MAX_REACH, max(1, np.ceil(max(float(half_u.max()), float(half_v.max())) - 0.5))))
    iu = np.rint(u).astype(np.int32)
    iv = np.rint(v).astype(np.int32)
    inside = (iu >= -reach) & (iu < w + reach) & (iv >= -reach) & (iv < h + reach)
    if not np.all(inside):
        iu, iv, u, v, z, half_u, half_v = (a[inside] for a in (iu, iv, u, v, z, half_u, half_v))
    du = iu.astype(np.float32) - u  # offset of the nearest centre from the point, in [-0.5, 0.5]
    dv = iv.astype(np.float32) - v
    pad = 2 * reach  # a point up to `reach` outside the image still covers pixels inside it
    wp, hp = w + 2 * pad, h + 2 * pad
    # The z-buffer runs on the int32 bit patterns of the (positive) float32 depths: they order the same
    # way and integer minimum.at is faster. Each pass is written separately: its indices follow the depth
    # image's raster order, so memory access stays nearly sequential (4x faster than one shuffled batch).
    buf = np.full(wp * hp, np.iinfo(np.int32).max, dtype=np.int32)
    zi = np.ascontiguousarray(z, dtype=np.float32).view(np.int32)
    base = ((iv + pad) * wp + (iu + pad)).astype(np.intp)  # ufunc.at is fastest with intp indices
    # Every footprint covers the 3x3 block's candidates; the wider ones (about half the points with the
    # Femto lens, a few at the periphery need 7x7) visit only the rings out to their own reach.
    groups: list[tuple[np.ndarray | None, range]] = [(None, range(-1, 2))]
    if reach > 1:
        need = np.ceil(np.maximum(half_u, half_v) - 0.5)
        for r in range(2, reach + 1):
            members = np.flatnonzero(need == r) if r < reach else np.flatnonzero(need >= r)
            if members.size:
                groups.append((members, range(-r, r + 1)))
    for subset, offsets in groups:
        if subset is None:
            b_, z_, du_, dv_, hu_, hv_ = base, zi, du, dv, half_u, half_v
        else:
            b_, z_, du_, dv_, hu_, hv_ = base[subset], zi[subset], du[subset], dv[subset], half_u[subset], half_v[subset]
        col_ok = {o: (np.abs(du_ + o) <= hu_) if o else None for o in offsets}
        row_ok = {o: (np.abs(dv_ + o) <= hv_) if o else None for o in offsets}
        for ov in offsets:
            for ou in offsets:
                if subset is not None and max(abs(ou), abs(ov)) <= 1:
                    continue  # already written by the 3x3 pass
                a, b = row_ok[ov], col_ok[ou]
                if a is None and b is None:
                    np.minimum.at(buf, b_, z_)
                    continue
                ok = (a & b) if (a is not None and b is not None) else (a if a is not None else b)
                sel = np.flatnonzero(np.asarray(ok))
                np.minimum.at(buf, b_[sel] + (ov * wp + ou), z_[sel])
    res = buf.reshape(hp, wp)[pad : pad + h, pad : pad + w]
    empty = res == np.iinfo(np.int32).max
    vals = res.view(np.float32).copy()
    vals[empty] = np.inf
    out.reshape(h, w)[:] = vals


@dataclass(frozen=True, slots=True)
class Registered:
    depth_m: np.ndarray  # (H, W) float32 metres, NaN invalid, in the colour image
    points_camera: np.ndarray  # (H, W, 3) float32 colour-camera points, NaN invalid


def register_frame(frame: RGBDFrame, depth_m: np.ndarray | None = None) -> Registered:
    """The frame's depth in the colour image plus the colour-frame point cloud.

    ``depth_m`` overrides the frame's own depth (e.g. a monocular estimate); a depth already at the colour
    size (registered rig, or a depth source working in the colour image) skips the registration.
    """
    d = frame.depth_m() if depth_m is None else np.asarray(depth_m, dtype=np.float32)
    color = frame.rig.color
    if d.shape == (color.height, color.width) and (depth_m is not None or frame.rig.registered):
        reg = d.astype(np.float32, copy=True)
        reg[~(reg > 0)] = np.nan
    else:
        reg = register_depth(d, frame.rig)
    return Registered(depth_m=reg, points_camera=deproject_image(reg, color))
