"""Footprint turns from masks, for scenes that carry masks but no measured turn.

Perception's grounding measures each object's footprint rectangle and the yaw of its long side on the
object's points (:mod:`plantorv.perception.grounding`), when the rig knows ``T_base_camera``. A scene
perceived without that calibration, written by hand or by another tool has masks and boxes but no
turn; :func:`complete_footprints` measures it from the mask: the mask pixels deprojected onto the
object's top plane (its rays cut with z = top, base frame), the yaw from their principal axis (from
the minimum-area rectangle when the footprint is near square, meaningful modulo 90°), the sides from
``footprint_m``, else from the axis-aligned size turned back by that yaw (the silhouette itself only
bounds them: a camera looking down at an angle also sees the side faces). Everything downstream reads
``footprint_m`` / ``footprint_yaw_rad`` from the scene: this is the one place a turn is measured
besides grounding.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from plantorv.geometry.placing import ELONGATED_RATIO
from plantorv.model.rig import RGBDRig
from plantorv.model.scene import Scene, SceneObject

MAX_PCA_PIXELS = 4000


def complete_footprints(scene: Scene) -> Scene:
    """``scene`` with ``footprint_m`` and ``footprint_yaw_rad`` measured from the mask for every object
    that has a mask and a base position but no turn yet (a rig with ``T_base_camera`` is needed)."""
    rig = scene.rig
    if rig is None or rig.T_base_camera is None:
        return scene
    objs = []
    changed = False
    for o in scene.objects:
        m = measure_footprint(o, rig) if o.footprint_yaw_rad is None else None
        if m is not None:
            yaw, long_m, short_m = m
            o = o.model_copy(update={"footprint_m": (long_m, short_m), "footprint_yaw_rad": math.atan2(math.sin(yaw), math.cos(yaw))})
            changed = True
        objs.append(o)
    return scene.model_copy(update={"objects": tuple(objs)}) if changed else scene


def measure_footprint(obj: SceneObject, rig: RGBDRig) -> tuple[float, float, float] | None:
    """(yaw of the long side, long side, short side) of ``obj`` from its mask (see the module docstring),
    or None without a mask, a top height or a calibrated rig."""
    top = _top_z(obj, rig)
    if top is None or obj.attributes.shape == "cylinder":
        return None
    axes = footprint_axes(obj, rig, top)
    if axes is None:
        return None
    yaw, length, width = axes
    sides = footprint_sides(obj, yaw, (length, width))
    if sides is not None:
        length, width = sides
    if width > length:
        yaw, length, width = yaw + math.pi / 2, width, length
    return yaw, float(length), float(width)


def _top_z(obj: SceneObject, rig: RGBDRig) -> float | None:
    """The height of the plane the mask outlines: a tray's rim, else the top face (grasp pixel and depth,
    else the box's top)."""
    if obj.size_m is not None and (obj.attributes.shape == "tray" or "tray" in obj.tag.lower()):
        return float(obj.size_m[2]) if obj.position_base_m is None else float(obj.position_base_m[2] + obj.size_m[2] / 2.0)
    if obj.grasp_px is not None and obj.grasp_depth_mm and rig.T_base_camera is not None:
        p = rig.T_base_camera.apply(rig.color.deproject(np.array([obj.grasp_px], dtype=float), obj.grasp_depth_mm / 1000.0))[0]
        if np.all(np.isfinite(p)):
            return float(p[2])
    if obj.position_base_m is not None and obj.size_m is not None:
        return float(obj.position_base_m[2] + obj.size_m[2] / 2.0)
    return None


def table_plane_points(rig: RGBDRig, uv: np.ndarray, z_base_m: float) -> np.ndarray:
    """Rays through pixels ``uv`` intersected with the horizontal plane z = ``z_base_m`` (base frame)."""
    assert rig.T_base_camera is not None
    rays = rig.T_base_camera.R @ np.c_[rig.color.pixel_to_normalized(uv), np.ones(len(uv))].T
    origin = rig.T_base_camera.t
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (z_base_m - origin[2]) / rays[2]
    pts = origin[:, None] + rays * s
    pts[:, ~(s > 0)] = np.nan
    return np.asarray(pts.T)


def footprint_axes(obj: SceneObject, rig: RGBDRig, top_z_base_m: float) -> tuple[float, float, float] | None:
    """(yaw of the major axis, major extent, minor extent) from the PCA of the mask pixels projected onto
    the object's top plane, or None without a mask."""
    if obj.mask is None or rig.T_base_camera is None:
        return None
    ys, xs = np.nonzero(obj.mask.decode())
    if xs.size < 5:
        return None
    if xs.size > MAX_PCA_PIXELS:
        pick = np.linspace(0, xs.size - 1, MAX_PCA_PIXELS).astype(int)
        xs, ys = xs[pick], ys[pick]
    pts = table_plane_points(rig, np.stack([xs, ys], axis=1).astype(float), top_z_base_m)[:, :2]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 5:
        return None
    centred = pts - pts.mean(axis=0)
    evals, evecs = np.linalg.eigh(np.cov(centred.T))
    major = evecs[:, int(np.argmax(evals))]
    if math.sqrt(max(evals.max(), 0.0) / max(evals.min(), 1e-18)) < ELONGATED_RATIO:
        # Near-square footprint: the covariance is isotropic and its eigenvectors are arbitrary, so
        # take the axis of the minimum-area rectangle instead (meaningful modulo 90°).
        (_, _), _, angle = cv2.minAreaRect((centred * 1000.0).astype(np.float32))
        yaw = math.radians(angle)
    else:
        yaw = math.atan2(float(major[1]), float(major[0]))
    # Extents measured along and across the yaw (OpenCV's side/angle pairing changed across versions).
    axis = np.array([math.cos(yaw), math.sin(yaw)])
    along, across = float(np.ptp(centred @ axis)), float(np.ptp(centred @ np.array([-axis[1], axis[0]])))
    if across > along:
        yaw, along, across = yaw + math.pi / 2, across, along
    return yaw, along, across


def footprint_sides(obj: SceneObject, yaw: float, mask_sides: tuple[float, float] | None) -> tuple[float, float] | None:
    """(extent along ``yaw``, extent across it) of the object's own footprint: ``footprint_m`` when the
    scene gives it, else the axis-aligned ``size_m`` turned back by ``yaw`` (bounded by the mask's)."""
    if obj.footprint_m is not None:
        long, short = max(obj.footprint_m), min(obj.footprint_m)
        if mask_sides is not None and mask_sides[1] > mask_sides[0]:
            return short, long  # the mask's yaw axis is its short side
        return long, short
    if obj.size_m is None or mask_sides is None:
        return None
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    sx, sy = float(obj.size_m[0]), float(obj.size_m[1])
    det = c * c - s * s
    if abs(det) > 0.25:
        along, across = (c * sx - s * sy) / det, (c * sy - s * sx) / det
    else:  # near 45°: the box cannot tell the sides apart; take a square of the same box
        along = across = (sx + sy) / 2.0 / (c + s)
    if along <= 0.0 or across <= 0.0:
        return None
    return min(along, mask_sides[0]), min(across, mask_sides[1])
