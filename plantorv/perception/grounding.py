"""Depth grounding: every mask gets a metric depth, a 3-D position, a base-frame box and a grasp point.

Depth (the paper's association variants, axial millimetres in the colour camera):

* ``mask-median``: median of the valid depths (finite, > 0) under the mask; when none is valid, the
  ``bbox-center`` rule is used and the method is recorded as ``bbox-center-fallback``.
* ``bbox-center``: depth at the integer bbox centre ``((2x+w)//2, (2y+h)//2)``; when invalid, the minimum
  valid depth of its 3×3 window; else null.
* ``depth_spread_mm``: median absolute deviation of the valid depths; ``confidence`` = valid fraction ×
  1 / (1 + MAD / 25 mm).

Geometry (table frame of :mod:`plantorv.perception.geometry`):

* ``position_camera_m``: mean of the object's valid points.
* **Base-frame box.** Top = 95th percentile of the object's heights above the table. Bottom = the surface
  it rests on: among the table (height 0), every tray floor and every other object's top whose footprint
  contains this object's footprint centre, the highest one not above the object's lowest visible point
  (+1 cm tolerance for occluded feet). The box is the footprint rectangle (minimum-area rectangle of the
  points in the table plane) from bottom to top; ``position_base_m`` is its centre in the base frame and
  ``size_m`` its extent along base x, y, z (the knowledge layer derives in / on / on_table from these).
  ``footprint_m`` is the rectangle's own (long, short) sides: a turned object's axis-aligned ``size_m``
  overstates the width a gripper must close around (a 10 × 5.5 cm charger at 70° spans 86 mm in y).
  Without ``T_base_camera`` the base fields are null and ``size_m`` gives the rectangle's sides and the
  height in the table frame.
* **Grasp point** (beyond the paper): the centre of the top face — the rectangle centre of the points
  within a few mm of the top (for a tray: the footprint centre at floor height) — projected into the
  colour image (``grasp_px``) with its axial depth (``grasp_depth_mm``). A bbox centre or mask median is
  pulled towards the visible side faces when seen from 35–60° above the table.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from plantorv.errors import PerceptionError
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.scene import Plane
from plantorv.model.transform import Transform
from plantorv.perception.base import FrameContext, Segment
from plantorv.perception.geometry import (
    Measure,
    box_corners,
    from_plane_frame,
    measure,
    polygon_overlap,
    rect_contains,
    rect_polygon,
    to_plane_frame,
)
from plantorv.perception.occlusion import footprint_cuts
from plantorv.perception.plane import heights
from plantorv.perception.registration import ray_grid

DEPTH_METHODS = ("mask-median", "bbox-center")
MAD_SCALE_MM = 25.0
SUPPORT_TOLERANCE_M = 0.01
TOP_EDGE_BAND_M = 0.005
# A block resting on another: the upper one's lowest visible point lies no more than STACK_GAP_M below
# the lower one's visible top and no more than STACK_HIDDEN_M above it, and its footprint covers at least
# STACK_OVERLAP of what is seen of the lower one's.
STACK_GAP_M = 0.012
STACK_HIDDEN_M = 0.03
STACK_OVERLAP = 0.3


@dataclass(frozen=True, slots=True)
class Grounded:
    bbox: tuple[int, int, int, int]
    centroid_px: tuple[float, float]
    depth_mm: float | None
    depth_method: str
    depth_spread_mm: float | None
    confidence: float
    position_camera_m: tuple[float, float, float] | None = None
    position_base_m: tuple[float, float, float] | None = None
    size_m: tuple[float, float, float] | None = None
    footprint_m: tuple[float, float] | None = None
    footprint_yaw_rad: float | None = None
    grasp_px: tuple[float, float] | None = None
    grasp_depth_mm: float | None = None
    measure: Measure | None = None
    bottom_m: float | None = None
    footprint_cut: tuple[bool, bool] = (False, False)  # (long, short) extent hidden by an occluder


def mask_bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        return (0, 0, 0, 0)
    return (int(xs.min()), int(ys.min()), int(xs.max() - xs.min() + 1), int(ys.max() - ys.min() + 1))


def bbox_center_depth(depth_m: np.ndarray, bbox: tuple[int, int, int, int]) -> float | None:
    """The paper's rule: depth at the integer bbox centre, else the minimum valid one of its 3x3 window."""
    x, y, w, h = bbox
    cx, cy = (2 * x + w) // 2, (2 * y + h) // 2
    hh, ww = depth_m.shape
    cx, cy = min(max(cx, 0), ww - 1), min(max(cy, 0), hh - 1)
    v = float(depth_m[cy, cx])
    if np.isfinite(v) and v > 0:
        return v
    win = depth_m[max(cy - 1, 0) : cy + 2, max(cx - 1, 0) : cx + 2]
    win = win[np.isfinite(win) & (win > 0)]
    return float(win.min()) if win.size else None


def _depth(ctx: FrameContext, mask: np.ndarray, bbox: tuple[int, int, int, int], method: str
           ) -> tuple[float | None, str, float | None, float]:
    d = ctx.depth_m[mask]
    d = d[np.isfinite(d) & (d > 0)]
    frac = d.size / max(int(mask.sum()), 1)
    spread = float(np.median(np.abs(d - np.median(d)))) * 1000.0 if d.size else None
    conf = frac / (1.0 + (spread or 0.0) / MAD_SCALE_MM)
    if method == "mask-median" and d.size:
        return float(np.median(d)) * 1000.0, "mask-median", spread, conf
    center = bbox_center_depth(ctx.depth_m, bbox)
    used = "bbox-center" if method == "bbox-center" else "bbox-center-fallback"
    if center is None:
        return None, "none", spread, 0.0
    return center * 1000.0, used, spread, conf if method == "bbox-center" else 0.2 * conf


def _project(camera: CameraIntrinsics, p: np.ndarray) -> tuple[float, float] | None:
    uv = camera.project(p.reshape(1, 3))[0]
    return (float(uv[0]), float(uv[1])) if np.all(np.isfinite(uv)) else None


def ground(ctx: FrameContext, segments: list[Segment], depth_method: str = "mask-median",
           heights_m: np.ndarray | None = None) -> list[Grounded]:
    """Ground every segment; ``ctx.support_plane`` must be set (the pipeline fits it). ``heights_m``: each
    pixel's height above that plane, when the caller has it (:func:`plantorv.perception.plane.heights`)."""
    if depth_method not in DEPTH_METHODS:
        raise PerceptionError(f"unknown depth method {depth_method!r}; choose one of {', '.join(DEPTH_METHODS)}")
    plane = ctx.support_plane
    rig = ctx.frame.rig
    hmap = None if plane is None else heights(ctx.points_camera, plane) if heights_m is None else heights_m
    first: list[tuple[Grounded, Segment]] = []
    for seg in segments:
        m = np.asarray(seg.mask, dtype=bool)
        bbox = mask_bbox(m)
        ys, xs = np.nonzero(m)
        centroid = (float(xs.mean()), float(ys.mean())) if xs.size else (0.0, 0.0)
        depth_mm, used, spread, conf = _depth(ctx, m, bbox, depth_method)
        pts = ctx.points_camera[m]
        pts = pts[np.isfinite(pts).all(axis=1)]
        pos_cam = tuple(float(v) for v in pts.mean(axis=0)) if pts.shape[0] else None
        meas = measure(pts, plane, tray=seg.kind_hint == "tray") if plane is not None else None
        if meas is not None and plane is not None and hmap is not None:
            extra = _top_edge_points(ctx, m, plane, hmap, meas.top_m)
            if extra.shape[0]:
                meas = measure(np.concatenate([pts, extra]), plane, tray=seg.kind_hint == "tray") or meas
        g = Grounded(bbox=bbox, centroid_px=centroid, depth_mm=depth_mm, depth_method=used,
                     depth_spread_mm=spread, confidence=float(np.clip(conf, 0.0, 1.0)),
                     position_camera_m=pos_cam, measure=meas)  # type: ignore[arg-type]
        first.append((g, seg))
    if plane is None:
        return [g for g, _ in first]
    first = _extend_supports(ctx, first, plane)
    assert hmap is not None
    cuts = footprint_cuts([(g.measure, seg) for g, seg in first], ctx.depth_m, hmap)
    return [replace(_finish(g, seg, first, plane, rig.color, rig.T_base_camera), footprint_cut=cut)
            for (g, seg), cut in zip(first, cuts, strict=True)]


def _rests_on(o: Measure, g: Measure, g_reach: np.ndarray) -> bool:
    """Does ``o`` stand on ``g`` with ``g``'s top face hidden under it? ``o``'s lowest visible point is at
    ``g``'s top (or above it: the overhang of a wider ``o`` hides the top of ``g``'s front faces from a
    camera looking down at 35-60°) and its footprint covers part of ``g_reach``, ``g``'s footprint swept
    away from the camera (:func:`_reach`)."""
    gap = o.low_m - g.top_m
    if not (-STACK_GAP_M <= gap <= STACK_HIDDEN_M and o.top_m > g.top_m + STACK_GAP_M):
        return False
    return polygon_overlap(g_reach, rect_polygon(o)) >= STACK_OVERLAP


def _reach(m: Measure) -> np.ndarray:
    """``m``'s footprint swept away from the camera until it is as deep as it is wide: a block under one as
    large or larger shows only its front faces, a strip that holds neither the upper block's centre nor its
    own. The camera's foot is the table frame's origin (:func:`to_plane_frame`)."""
    d = np.asarray(m.center_ab, dtype=float)
    n = float(np.hypot(*d))
    return rect_polygon(m, (float(d[0] / n), float(d[1] / n)) if n > 1e-9 else (0.0, 0.0))


def _extend_supports(ctx: FrameContext, items: list[tuple[Grounded, Segment]], plane: Plane
                     ) -> list[tuple[Grounded, Segment]]:
    """An object with another resting on it has the far part of its top face hidden: its footprint is
    re-measured including the corners of what it supports. Done from the top of a stack down, so the
    middle block of a tower lends its widened footprint to the one below."""
    out = list(items)
    order = sorted((i for i, (g, seg) in enumerate(items) if g.measure is not None and seg.kind_hint != "tray"),
                   key=lambda i: -items[i][0].measure.top_m)  # type: ignore[union-attr]
    for i in order:
        g, seg = out[i]
        gm = g.measure
        assert gm is not None
        reach = _reach(gm)
        corners, contact = [], []
        for j in order:
            o = out[j][0]
            om = o.measure
            if j == i or om is None:
                continue
            on_top = abs(_support_height(o, out) - gm.top_m) < SUPPORT_TOLERANCE_M and rect_contains(
                gm, om.center_ab, margin=0.005)
            hidden = _rests_on(om, gm, reach)
            if on_top or hidden:
                corners.append(rect_polygon(om))
            if hidden and (not on_top or om.low_m > gm.top_m + STACK_GAP_M):
                # (On it by the support rule, yet its foot is seen well above our top: a wider block whose
                # overhang hides our upper part, as over a low band of a small block.)
                contact.append(om.low_m)
        if corners:
            pts = ctx.points_camera[seg.mask]
            pts = pts[np.isfinite(pts).all(axis=1)]
            m2 = measure(pts, plane, extra_ab=np.concatenate(corners)) or gm
            if contact and min(contact) > m2.top_m:
                # The top face is under what rests on it: it is where that object's sides end.
                m2 = replace(m2, top_m=min(contact))
            out[i] = (replace(g, measure=m2), seg)
    return out


def _top_edge_points(ctx: FrameContext, mask: np.ndarray, plane: Plane, hmap: np.ndarray, top: float) -> np.ndarray:
    """Points for the mask pixels next to the top face that have no depth, on the top-face plane.

    A depth sensor drops the pixels on both sides of a depth jump (flying-pixel filtering), so the far
    edge of a top face (seen against the table behind it) loses a pixel row while its near edge (a
    crease with the front face) does not; the footprint centre would then move towards the camera.
    Those pixels are in the colour mask, so their rays are intersected with the plane at the top height.
    """
    top_face = mask & (hmap >= top - TOP_EDGE_BAND_M)
    if not top_face.any():
        return np.zeros((0, 3))
    near = cv2.dilate(top_face.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    missing = mask & near & ~np.isfinite(ctx.depth_m)
    if not missing.any():
        return np.zeros((0, 3))
    g = ray_grid(ctx.frame.rig.color)
    rays = np.stack([g.x[missing], g.y[missing], np.ones(int(missing.sum()), np.float32)], axis=1).astype(np.float64)
    n = np.asarray(plane.normal, dtype=np.float64)
    denom = rays @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (top - plane.d) / denom  # n·(t r) + d = top
    ok = np.isfinite(t) & (t > 0)
    return np.asarray(rays[ok] * t[ok, None])


def _support_height(g: Grounded, others: list[tuple[Grounded, Segment]]) -> float:
    m = g.measure
    assert m is not None
    best = 0.0
    for o, seg in others:
        om = o.measure
        if o is g or om is None or not rect_contains(om, m.center_ab, margin=0.005):
            continue
        surface = om.floor_m if seg.kind_hint == "tray" and om.floor_m is not None else om.top_m
        if seg.kind_hint != "tray" and om.top_m >= m.top_m - 0.005:
            continue  # not below us
        if best < surface <= m.low_m + SUPPORT_TOLERANCE_M:
            best = surface
    return best


def _finish(g: Grounded, seg: Segment, all_: list[tuple[Grounded, Segment]], plane: Plane,
            color: CameraIntrinsics, t_base_camera: Transform | None) -> Grounded:
    m = g.measure
    if m is None:
        return g
    tray = seg.kind_hint == "tray"
    bottom = 0.0 if tray else _support_height(g, all_)
    top = max(m.top_m, bottom + 0.002)
    grasp_h = m.floor_m if tray and m.floor_m is not None else m.top_m
    grasp_cam = from_plane_frame(np.array([[*m.top_center_ab, grasp_h]]), plane)[0]
    grasp_px = _project(color, grasp_cam)
    grasp_depth = float(grasp_cam[2]) * 1000.0 if grasp_cam[2] > 0 else None
    corners_cam = from_plane_frame(box_corners(m, bottom, top), plane)
    yaw: float | None = None
    if t_base_camera is not None:
        cb = t_base_camera.apply(corners_cam)
        lo, hi = cb.min(axis=0), cb.max(axis=0)
        # box_corners orders (−,−,bottom) first and (+,−,bottom) fifth: that edge is the first side.
        edge = cb[4] - cb[0] if m.size_ab[0] >= m.size_ab[1] else cb[2] - cb[0]
        yaw = float(np.arctan2(edge[1], edge[0]))
        pos_base: tuple[float, float, float] | None = tuple(float(v) for v in (lo + hi) / 2)  # type: ignore[assignment]
        size: tuple[float, float, float] = (float(hi[0] - lo[0]), float(hi[1] - lo[1]), float(hi[2] - lo[2]))
    else:
        pos_base = None
        size = (float(m.size_ab[0]), float(m.size_ab[1]), float(top - bottom))
    footprint = (float(max(m.size_ab)), float(min(m.size_ab)))
    return replace(g, position_base_m=pos_base, size_m=size, footprint_m=footprint, footprint_yaw_rad=yaw,
                   grasp_px=grasp_px, grasp_depth_mm=grasp_depth, bottom_m=bottom)


__all__ = ["Grounded", "bbox_center_depth", "ground", "mask_bbox", "to_plane_frame"]
