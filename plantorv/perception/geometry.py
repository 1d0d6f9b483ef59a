"""Metric shape of one mask: its points in a table-aligned frame, its top, its footprint rectangle.

The table frame has axes e1, e2 in the support plane and n its normal (see :func:`plane_basis`), so a
point is (a, b, height). The footprint is the minimum-area rectangle of the object's points in (a, b):
for a box or a tray it is the outline, for a cylinder the square around the circle; its centre is the
object's centre however much of the object the camera sees, because both are centrally symmetric.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plantorv.model.scene import Plane
from plantorv.perception.plane import plane_basis

TOP_BAND_M = 0.006  # points within this of the top height belong to the top face
TRAY_RIM_BAND_M = 0.015  # a tray's outline: its points within this of the rim height
TRAY_RIM_MIN_SHARE = 0.1  # ... when they are at least this share of its points (else all of them)
TOP_PERCENTILE = 95.0
TOP_REFINE_M = 0.005
LOW_PERCENTILE = 2.0
# Heights are binned this finely to find where the object's body ends below: a run of nearly empty bins
# this tall separates it from stray points under it (table pixels caught at a top face's far edge).
LOW_BIN_M = 0.005
LOW_GAP_M = 0.015
LOW_EMPTY_SHARE = 0.005


@dataclass(frozen=True, slots=True)
class Measure:
    n_points: int
    top_m: float  # robust top height above the plane
    low_m: float  # lowest visible height (robust)
    center_ab: tuple[float, float]  # footprint rectangle centre in the plane frame
    size_ab: tuple[float, float]  # footprint rectangle sides (long, short), metres
    angle_deg: float
    top_center_ab: tuple[float, float]  # centre of the top face (= footprint centre, see measure())
    top_fill: float  # top-face hull area / its rectangle's area: ~1 box, ~pi/4 disc
    floor_m: float | None  # trays: height of the floor


def to_plane_frame(points: np.ndarray, plane: Plane) -> np.ndarray:
    """(N, 3) camera points → (N, 3) (a, b, height) in the table frame."""
    basis = plane_basis(plane)
    q = np.asarray(points, dtype=np.float64) @ basis.T
    q[:, 2] += plane.d
    return q


def from_plane_frame(q: np.ndarray, plane: Plane) -> np.ndarray:
    """(N, 3) (a, b, height) → camera points."""
    basis = plane_basis(plane)
    q = np.asarray(q, dtype=np.float64).reshape(-1, 3).copy()
    q[:, 2] -= plane.d
    return q @ basis


def footprint_rect(ab: np.ndarray) -> tuple[tuple[float, float], tuple[float, float], float, float]:
    """Robust minimum-area rectangle of (N, 2) points in metres → centre, (w, h), angle (deg), fill.

    The orientation comes from cv2.minAreaRect; the extents along its two axes are then the 1st–99th
    percentiles, so a few stray points (mixed pixels at depth edges) do not move the centre. ``fill`` is
    the points' convex-hull area over the rectangle's: ~1 for a box, ~π/4 for a disc.
    """
    pts = np.ascontiguousarray(ab, dtype=np.float32) * 1000.0  # millimetres: minAreaRect rounds tiny values
    (_, _), (_, _), ang = cv2.minAreaRect(pts)
    t = np.radians(ang)
    axes = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]])
    uv = pts.astype(np.float64) @ axes.T
    lo = np.percentile(uv, 1, axis=0)
    hi = np.percentile(uv, 99, axis=0)
    mid = (lo + hi) / 2 @ axes
    w, h = hi - lo
    fill = 1.0
    if pts.shape[0] >= 3:
        (_, _), (rw, rh), _ = cv2.minAreaRect(pts)
        fill = float(cv2.contourArea(cv2.convexHull(pts))) / max(float(rw * rh), 1e-9)
    return (float(mid[0]) / 1000.0, float(mid[1]) / 1000.0), (float(w) / 1000.0, float(h) / 1000.0), float(ang), fill


def lowest_visible(hv: np.ndarray, top: float) -> float:
    """The lowest visible height of the object's body (robust): the low percentile of the heights above
    the first gap of ``LOW_GAP_M`` with (almost) no points, walking down from the top. Without a gap it is
    the low percentile of them all, so an object seen down to its foot keeps its foot."""
    edges = np.arange(min(float(hv.min()), top) - LOW_BIN_M, top + 2 * LOW_BIN_M, LOW_BIN_M)
    hist, _ = np.histogram(hv, bins=edges)
    empty = hist <= max(2, LOW_EMPTY_SHARE * hv.size)
    need = round(LOW_GAP_M / LOW_BIN_M)
    run = 0
    for i in range(hist.size - 1, -1, -1):
        if edges[i] > top:
            continue
        run = run + 1 if empty[i] else 0
        if run >= need:
            body = hv[hv >= edges[i + need]]
            if body.size >= 5:
                return float(np.percentile(body, LOW_PERCENTILE))
            break
    return float(np.percentile(hv, LOW_PERCENTILE))


def measure(points: np.ndarray, plane: Plane, tray: bool = False, extra_ab: np.ndarray | None = None) -> Measure | None:
    """``points``: (N, 3) valid camera points of one object. None when there are too few.

    ``extra_ab``: (M, 2) plane points known to lie over the footprint (the corners of an object resting
    on this one, which hides the far part of its top face).
    """
    p = np.asarray(points)
    p = p[np.isfinite(p).all(axis=1)]
    if p.shape[0] < 5:
        return None
    q = to_plane_frame(p, plane)
    hv = q[:, 2]
    # A high percentile finds the top face; the median of the points near it then removes the noise bias a
    # percentile alone has (+2 sigma at the 95th).
    rough = float(np.percentile(hv, TOP_PERCENTILE))
    top = float(np.median(hv[hv >= rough - TOP_REFINE_M]))
    low = lowest_visible(hv, top)
    ab = q[:, :2]
    # Drop the lowest sliver: mixed pixels at the foot of an object smear onto the table.
    if tray:
        # A tray's outline is its rim: the upper part of its walls. Lower down its mask may hold a sliver of
        # a neighbour's foot (a block of its colour standing against it), which would widen the rectangle.
        body = ab[hv >= top - TRAY_RIM_BAND_M]
        if body.shape[0] < TRAY_RIM_MIN_SHARE * ab.shape[0]:
            body = ab
    else:
        body = ab[hv > low + 0.2 * (top - low)] if (top - low) > 0.01 else ab
    if body.shape[0] < 5:
        body = ab
    if extra_ab is not None and len(extra_ab):
        # Repeat the corners so the percentile trimming of footprint_rect cannot discard them.
        reps = max(1, int(0.02 * body.shape[0]))
        body = np.concatenate([body, np.repeat(np.asarray(extra_ab, dtype=float), reps, axis=0)])
    center, size, ang, _ = footprint_rect(body)
    # Shape cue from the top face alone: a disc fills ~π/4 of its rectangle, a box's top ~1; side faces
    # would blur the difference.
    top_ab = ab[hv >= top - max(TOP_BAND_M, 0.1 * (top - low))]
    fill = footprint_rect(top_ab)[3] if top_ab.shape[0] >= 5 else 1.0
    floor = None
    if tray:
        floor_pts = hv[hv < low + 0.3 * (top - low)]
        floor = float(np.median(floor_pts)) if floor_pts.size else low
    # The grasp point's (a, b) is the footprint centre, not the centre of the visible top-face pixels: the
    # lower block of a stack or an object behind another shows only part of its top face.
    top_c = center
    return Measure(
        n_points=int(p.shape[0]), top_m=top, low_m=low, center_ab=center, size_ab=size, angle_deg=ang,
        top_center_ab=top_c, top_fill=fill, floor_m=floor,
    )


def rect_contains(m: Measure, ab: tuple[float, float], margin: float = 0.0) -> bool:
    """Is plane point ``ab`` inside ``m``'s footprint rectangle (cv2 angle convention)?"""
    t = np.radians(m.angle_deg)
    c, s = np.cos(t), np.sin(t)
    dx, dy = ab[0] - m.center_ab[0], ab[1] - m.center_ab[1]
    u, v = c * dx + s * dy, -s * dx + c * dy
    return abs(u) <= m.size_ab[0] / 2 + margin and abs(v) <= m.size_ab[1] / 2 + margin


def rect_polygon(m: Measure, away_ab: tuple[float, float] | None = None) -> np.ndarray:
    """(4 or more, 2) corners of ``m``'s footprint rectangle; with ``away_ab`` (a unit direction in the
    plane) the rectangle is swept along it until the footprint is as deep as it is wide: the extent of an
    object that shows only the faces turned to the camera."""
    corners = box_corners(m, 0.0, 0.0)[::2, :2][[0, 1, 3, 2]]  # round the rectangle
    if away_ab is None:
        return corners
    depth = max(m.size_ab) - min(m.size_ab)
    swept = np.concatenate([corners, corners + depth * np.asarray(away_ab, dtype=float)])
    return swept[np.asarray(cv2.convexHull(swept.astype(np.float32), returnPoints=False), dtype=np.intp).ravel()]


def polygon_overlap(a: np.ndarray, b: np.ndarray) -> float:
    """Share of convex polygon ``a``'s area (plane metres) that convex polygon ``b`` covers (0..1)."""
    pa = np.ascontiguousarray(a * 1000.0, dtype=np.float32)
    pb = np.ascontiguousarray(b * 1000.0, dtype=np.float32)
    area = float(cv2.contourArea(pa))
    if area <= 0:
        return 0.0
    inter, _ = cv2.intersectConvexConvex(pa, pb)
    return float(min(1.0, inter / area))


def box_corners(m: Measure, bottom: float, top: float) -> np.ndarray:
    """The 8 corners (a, b, height) of the object's box: footprint rectangle from ``bottom`` to ``top``."""
    t = np.radians(m.angle_deg)
    ax = np.array([np.cos(t), np.sin(t)])
    ay = np.array([-np.sin(t), np.cos(t)])
    c = np.array(m.center_ab)
    out = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            xy = c + sx * m.size_ab[0] / 2 * ax + sy * m.size_ab[1] / 2 * ay
            out.append((xy[0], xy[1], bottom))
            out.append((xy[0], xy[1], top))
    return np.array(out)
