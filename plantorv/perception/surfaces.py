"""The organised point cloud's surface: normals, depth edges scaled by the sensor's noise, flying pixels,
concave creases (after PCL's organised edge detection and LCCP's convexity test, Stein et al. 2014).

All functions take (H, W, 3) camera points with NaN where invalid and work on pixel neighbours at a
baseline ``r`` (pixels) chosen so that it spans about ``baseline_m`` on the surface: short enough to keep
creases sharp, long enough that the sensor's noise does not dominate the normal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


def baseline_px(fx: float, depth_m: float, baseline_m: float = 0.008, lo: int = 2, hi: int = 12) -> int:
    """The pixel offset spanning ``baseline_m`` at ``depth_m`` for a camera of focal length ``fx``."""
    if not (math.isfinite(depth_m) and depth_m > 0):
        return lo
    return int(min(hi, max(lo, round(baseline_m * fx / depth_m))))


def smooth_points(points: np.ndarray, k: int) -> np.ndarray:
    """Points averaged over a k×k window of valid neighbours (NaN where the centre is invalid): the
    normals are taken from these, so single-pixel noise does not tilt them."""
    if k <= 1:
        return points
    valid = np.isfinite(points[..., 2])
    w = cv2.boxFilter(valid.astype(np.float32), -1, (k, k), normalize=False)
    out = np.empty_like(points)
    for c in range(3):
        v = np.where(valid, points[..., c], 0.0).astype(np.float32)
        out[..., c] = cv2.boxFilter(v, -1, (k, k), normalize=False) / np.maximum(w, 1.0)
    out[~valid] = np.nan
    return out


def normals(points: np.ndarray, r: int) -> np.ndarray:
    """(H, W, 3) unit normals from central differences at offset ``r``, oriented towards the camera
    (n·p < 0); NaN where a neighbour is missing and in the ``r``-pixel border."""
    p = np.asarray(points, dtype=np.float32)
    hh, ww = p.shape[:2]
    out = np.full(p.shape, np.nan, dtype=np.float32)
    if hh <= 2 * r or ww <= 2 * r:
        return out
    core = (slice(r, hh - r), slice(r, ww - r))
    dx = p[r:hh - r, 2 * r:] - p[r:hh - r, : ww - 2 * r]
    dy = p[2 * r:, r:ww - r] - p[: hh - 2 * r, r:ww - r]
    nx = dx[..., 1] * dy[..., 2] - dx[..., 2] * dy[..., 1]
    ny = dx[..., 2] * dy[..., 0] - dx[..., 0] * dy[..., 2]
    nz = dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = 1.0 / np.sqrt(nx * nx + ny * ny + nz * nz)
        c = p[core]
        sign = np.where(nx * c[..., 0] + ny * c[..., 1] + nz * c[..., 2] > 0, -inv, inv)
    out[core] = np.stack([nx * sign, ny * sign, nz * sign], axis=-1)
    return out


@dataclass(frozen=True, slots=True, eq=False)
class Surface:
    """The organised cloud's surface on a grid of every ``step``-th pixel: smoothed points, normals at a
    baseline of ``r`` grid pixels. Normals at a baseline of several pixels vary slowly, so a 1080p frame
    needs them on no finer grid than a VGA one (``step`` 2)."""

    points: np.ndarray  # (h, w, 3) on the grid
    normals: np.ndarray  # (h, w, 3)
    r: int
    step: int

    def full(self, grid_mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
        """A grid mask back at the image's size (each grid pixel covers ``step × step`` pixels)."""
        if self.step == 1:
            return grid_mask[: shape[0], : shape[1]]
        up = np.repeat(np.repeat(grid_mask, self.step, axis=0), self.step, axis=1)
        return np.ascontiguousarray(up[: shape[0], : shape[1]])


def surface(points: np.ndarray, fx: float, depth_m: float, baseline_m: float = 0.008) -> Surface:
    """:class:`Surface` of (H, W, 3) camera points at a baseline of ``baseline_m`` at depth ``depth_m``
    (``fx`` the camera's focal length in pixels)."""
    r = baseline_px(fx, depth_m, baseline_m, hi=24)
    step = max(1, r // 4)
    grid = smooth_points(np.ascontiguousarray(points[::step, ::step]), 3)
    rg = max(2, round(r / step))
    return Surface(points=grid, normals=normals(grid, rg), r=rg, step=step)


def flying(points: np.ndarray, nrm: np.ndarray, max_angle_deg: float = 78.0) -> np.ndarray:
    """Pixels whose surface is seen nearly edge-on: at silhouettes a sensor mixes foreground and background
    into points strung along the viewing ray, so their normal is almost perpendicular to it."""
    ray = points / np.linalg.norm(points, axis=-1, keepdims=True)
    c = np.abs(np.einsum("...i,...i->...", nrm, ray))
    with np.errstate(invalid="ignore"):
        return np.asarray(c < math.cos(math.radians(max_angle_deg)))


def concave_creases(points: np.ndarray, nrm: np.ndarray, r: int, min_angle_deg: float = 40.0,
                    max_gap_m: float = 0.03) -> np.ndarray:
    """Pixels on a concave crease: the normals at ±r along x or y turn towards each other by more than
    ``min_angle_deg`` (LCCP's convexity test (n1 − n2)·(p1 − p2) < 0), where the surface is continuous
    (the two points closer than ``max_gap_m``). Where one object stands on another, or a handle meets a
    body, the surfaces meet in such a crease; the faces of a box meet in convex ones, a bowl's inside
    curves too gently."""
    thr = np.float32(2.0 * math.sin(math.radians(min_angle_deg) / 2.0))  # |n1 − n2| at that angle
    hh, ww = points.shape[:2]
    out = np.zeros((hh, ww), dtype=bool)
    if hh <= 2 * r or ww <= 2 * r:
        return out
    for axis in (1, 0):
        if axis == 1:
            p1, p2, n1, n2 = points[:, : ww - 2 * r], points[:, 2 * r:], nrm[:, : ww - 2 * r], nrm[:, 2 * r:]
            target = out[:, r:ww - r]
        else:
            p1, p2, n1, n2 = points[: hh - 2 * r], points[2 * r:], nrm[: hh - 2 * r], nrm[2 * r:]
            target = out[r:hh - r]
        d = p1 - p2
        dn = n1 - n2
        dist = np.sqrt(np.einsum("...i,...i->...", d, d))
        with np.errstate(invalid="ignore", divide="ignore"):
            conv = np.einsum("...i,...i->...", dn, d) / dist
            target |= (conv < -thr) & (dist < max_gap_m)
    return out


def depth_edges(depth: np.ndarray, sigma: np.ndarray, jump_m: float, jump_rel: float, k_sigma: float = 4.0
                ) -> np.ndarray:
    """Pixels next to a depth jump larger than ``jump_m + jump_rel·z + k_sigma·σ(z)`` (3×3 neighbours)."""
    z = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
    zmax = cv2.dilate(z, np.ones((3, 3), np.uint8))
    big = np.where(z > 0, z, np.float32(1e3))
    zmin = cv2.erode(big, np.ones((3, 3), np.uint8))
    thr = np.float32(jump_m) + np.float32(jump_rel) * z + np.float32(k_sigma) * sigma.astype(np.float32)
    valid = z > 0
    return np.asarray(valid & (((zmax - z) > thr) | ((z - zmin) > thr)))
