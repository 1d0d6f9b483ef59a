"""The organised point cloud's surface: normals, depth edges scaled by the sensor's noise, flying pixels,
concave creases (after PCL's organised edge detection and LCCP's convexity test, Stein et al. 2014).

All functions take (H, W, 3) camera points with NaN where invalid and work on pixel neighbours at a
baseline ``r`` (pixels) chosen so that it spans about ``baseline_m`` on the surface: short enough to keep
creases sharp, long enough that the sensor's noise does not dominate the normal.
"""

from __future__ import annotations

import math

import cv2
import numpy as np


def baseline_px(fx: float, depth_m: float, baseline_m: float = 0.008, lo: int = 2, hi: int = 12) -> int:
    """The pixel offset spanning ``baseline_m`` at ``depth_m`` for a camera of focal length ``fx``."""
    if not (math.isfinite(depth_m) and depth_m > 0):
        return lo
    return int(min(hi, max(lo, round(baseline_m * fx / depth_m))))


def _shift(a: np.ndarray, dy: int, dx: int) -> np.ndarray:
    """``out[y, x] = a[y + dy, x + dx]`` with NaN outside the image."""
    out = np.full_like(a, np.nan)
    hh, ww = a.shape[:2]
    ys = slice(max(0, -dy), min(hh, hh - dy))
    xs = slice(max(0, -dx), min(ww, ww - dx))
    yt = slice(max(0, dy), min(hh, hh + dy))
    xt = slice(max(0, dx), min(ww, ww + dx))
    out[ys, xs] = a[yt, xt]
    return out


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
    (n·p < 0); NaN where a neighbour is missing."""
    dx = _shift(points, 0, r) - _shift(points, 0, -r)
    dy = _shift(points, r, 0) - _shift(points, -r, 0)
    n = np.cross(dx, dy)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        n = n / norm
        flip = np.einsum("...i,...i->...", n, points) > 0
    n[flip] *= -1.0
    return n.astype(np.float32)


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
    thr = 2.0 * math.sin(math.radians(min_angle_deg) / 2.0)  # |n1 − n2| at that angle
    out = np.zeros(points.shape[:2], dtype=bool)
    for dy, dx in ((0, r), (r, 0)):
        p1, p2 = _shift(points, -dy, -dx), _shift(points, dy, dx)
        n1, n2 = _shift(nrm, -dy, -dx), _shift(nrm, dy, dx)
        d = p1 - p2
        dist = np.linalg.norm(d, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            conv = np.einsum("...i,...i->...", n1 - n2, d) / dist
            out |= (conv < -thr) & (dist < max_gap_m)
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
