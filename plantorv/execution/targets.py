"""Where things are, in the robot base frame: grasp points from the scene, place points, free spots.

A grasp comes from the scene's grasp pixel and depth (top-surface centre), deprojected through the
colour intrinsics and mapped by ``T_base_camera``; the yaw from the principal axis of the mask
pixels deprojected onto that top surface. :class:`Belief` keeps the positions up to date while the
plan runs, so a block placed on another is found where it was put, not where the photo saw it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution.robot import GRIPPER_MAX_WIDTH_M
from plantorv.knowledge.state import SymbolicState
from plantorv.logs import get_logger
from plantorv.model.rig import RGBDRig
from plantorv.model.scene import Scene, SceneObject

GRIP_CLEARANCE_M = 0.02  # opening beyond the object's width before closing
ELONGATED_RATIO = 1.5  # major/minor extent above which the object is treated as a bar (yaw mod 180°)
MAX_PCA_PIXELS = 4000
log = get_logger("execution")


@dataclass(frozen=True, slots=True)
class ObjectPose:
    """An object's belief state: centre of its top surface, footprint extents, yaw, height."""

    scene_id: str
    kind: str
    top_m: tuple[float, float, float]
    yaw_rad: float
    width_m: float  # extent across the fingers (the minor axis)
    length_m: float  # extent along the major axis
    height_m: float

    @property
    def xy(self) -> tuple[float, float]:
        return (self.top_m[0], self.top_m[1])

    def moved_to(self, x: float, y: float, bottom_z: float, yaw: float) -> ObjectPose:
        return replace(self, top_m=(x, y, bottom_z + self.height_m), yaw_rad=yaw)


def wrap_yaw(yaw: float, period: float) -> float:
    """``yaw`` folded into (−period/2, period/2]."""
    y = math.fmod(yaw + period / 2.0, period)
    if y <= 0:
        y += period
    return y - period / 2.0


def _base_points(rig: RGBDRig, uv: np.ndarray, depth_m: float) -> np.ndarray:
    assert rig.T_base_camera is not None
    return rig.T_base_camera.apply(rig.color.deproject(uv, depth_m))


def grasp_point(obj: SceneObject, rig: RGBDRig | None) -> np.ndarray:
    """Top-surface centre in the base frame: grasp pixel + depth → camera → base, else the stored position."""
    if obj.grasp_px is not None and obj.grasp_depth_mm and rig is not None and rig.T_base_camera is not None:
        p = _base_points(rig, np.array([obj.grasp_px], dtype=float), obj.grasp_depth_mm / 1000.0)[0]
        if np.all(np.isfinite(p)):
            return np.asarray(p)
    if obj.position_base_m is not None:
        p = np.array(obj.position_base_m, dtype=float)
        if obj.size_m is not None:
            p[2] += obj.size_m[2] / 2.0  # position is the centroid; the grasp is on top
        return p
    raise ExecutionError(
        f"object {obj.id!r} has neither a grasp pixel with depth (and a rig with T_base_camera) nor a base "
        "position; run perception with a calibrated rig (plantorv calibrate)"
    )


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


def footprint_axes(obj: SceneObject, rig: RGBDRig | None, top_z_base_m: float) -> tuple[float, float, float] | None:
    """(yaw of the major axis, major extent, minor extent) from the PCA of the mask pixels projected onto
    the object's top plane, or None without a mask or a calibrated rig."""
    if obj.mask is None or rig is None or rig.T_base_camera is None:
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
        (_, _), (w, h), angle = cv2.minAreaRect((centred * 1000.0).astype(np.float32))
        yaw = math.radians(angle)
        return yaw, max(w, h) / 1000.0, min(w, h) / 1000.0
    minor = np.array([-major[1], major[0]])
    yaw = math.atan2(float(major[1]), float(major[0]))
    return yaw, float(np.ptp(centred @ major)), float(np.ptp(centred @ minor))


def object_pose(obj: SceneObject, rig: RGBDRig | None, kind: str) -> ObjectPose:
    top = grasp_point(obj, rig)
    size = obj.size_m
    height = float(size[2]) if size is not None else float(max(top[2], 0.0))
    plane_z = float(top[2])
    if kind == "tray" and size is not None:
        plane_z = float(size[2])  # the mask outlines the rim, not the floor the grasp point is on
    axes = footprint_axes(obj, rig, plane_z)
    if axes is not None:
        yaw, length, width = axes
    elif size is not None:
        yaw, length, width = 0.0, float(max(size[0], size[1])), float(min(size[0], size[1]))
        if size[1] > size[0]:
            yaw = math.pi / 2
    else:
        yaw, length, width = 0.0, 0.0, 0.0
    # A square footprint looks the same every 90°; a bar every 180°: turn the wrist as little as possible.
    period = math.pi if width > 0 and length / width > ELONGATED_RATIO else math.pi / 2
    return ObjectPose(obj.id, kind, (float(top[0]), float(top[1]), float(top[2])), wrap_yaw(yaw, period), width, length, height)


def grip_width(pose: ObjectPose) -> tuple[float, float]:
    """(pre-grasp opening, expected closed width) for the 2F-85; refuses objects wider than the stroke."""
    if pose.width_m > GRIPPER_MAX_WIDTH_M - 0.005:
        raise ExecutionError(
            f"object {pose.scene_id!r} is {pose.width_m * 1000:.0f} mm across; the 2F-85 opens to "
            f"{GRIPPER_MAX_WIDTH_M * 1000:.0f} mm"
        )
    return min(pose.width_m + GRIP_CLEARANCE_M, GRIPPER_MAX_WIDTH_M), pose.width_m


class Belief:
    """Execution's view of where every plan symbol is, updated as objects are moved."""

    def __init__(self, poses: dict[str, ObjectPose], symbols: dict[str, str], state: SymbolicState) -> None:
        self.poses = dict(poses)  # scene id → pose
        self.symbols = dict(symbols)  # plan symbol → scene id
        self.state = state
        self.problems: dict[str, str] = {}  # scene id → why it has no pose

    @classmethod
    def from_scene(cls, scene: Scene, symbols: dict[str, str], state: SymbolicState) -> Belief:
        kinds = {o.scene_id: o.type for o in state.objects}
        poses: dict[str, ObjectPose] = {}
        problems: dict[str, str] = {}
        for obj in scene.objects:
            kind = kinds.get(obj.id) or (obj.attributes.shape or "unknown")
            try:
                poses[obj.id] = object_pose(obj, scene.rig, kind)
            except ExecutionError as exc:
                problems[obj.id] = str(exc)  # only an error if the plan touches it (raised from pose_of)
        belief = cls(poses, symbols or {o.symbol: o.scene_id for o in state.objects}, state)
        belief.problems = problems
        return belief

    def scene_id(self, symbol: str) -> str:
        return self.symbols.get(symbol, symbol)

    def pose_of(self, symbol: str) -> ObjectPose:
        sid = self.scene_id(symbol)
        if sid not in self.poses:
            why = self.problems.get(sid, "it is not in the scene; check that the plan was made for this scene")
            raise ExecutionError(f"plan object {symbol!r} (scene id {sid!r}) has no usable position: {why}")
        return self.poses[sid]

    def region_center(self, symbol: str) -> tuple[float, float]:
        for r in self.state.regions:
            if r.symbol == symbol:
                return (float(r.center_m[0]), float(r.center_m[1]))
        raise ExecutionError(f"plan region {symbol!r} is not in the plan's state; re-plan for this scene")

    def moved(self, symbol: str, x: float, y: float, bottom_z: float, yaw: float) -> None:
        sid = self.scene_id(symbol)
        self.poses[sid] = self.poses[sid].moved_to(x, y, bottom_z, yaw)

    def free_spot(self, symbol: str, reach: tuple[float, float], margin_m: float = 0.03) -> tuple[float, float]:
        """A table spot within reach that no other object's footprint covers (nearest to where it was)."""
        me = self.pose_of(symbol)
        radius = max(me.length_m, me.width_m) / 2.0 + margin_m
        others = [p for sid, p in self.poses.items() if sid != me.scene_id]
        best: tuple[float, tuple[float, float]] | None = None
        for r in np.linspace(reach[0] + radius, reach[1] - radius, 8):
            for a in np.linspace(-math.pi / 2, math.pi / 2, 25):
                x, y = float(r * math.cos(a)), float(r * math.sin(a))
                if all(math.hypot(x - o.xy[0], y - o.xy[1]) > radius + max(o.length_m, o.width_m) / 2.0 for o in others):
                    d = math.hypot(x - me.xy[0], y - me.xy[1])
                    if best is None or d < best[0]:
                        best = (d, (x, y))
        if best is None:
            raise ExecutionError(f"no free table spot within reach to put {symbol!r} down")
        return best[1]

    def tray_slot(self, symbol: str, tray_symbol: str, wall_m: float = 0.008) -> tuple[float, float]:
        """A spot on the tray floor clear of what is already in it.

        Slots fill from one end of the tray's long axis so a second object still fits beside the first.
        """
        me, tray = self.pose_of(symbol), self.pose_of(tray_symbol)
        clearance = 0.005

        def radius(p: ObjectPose) -> float:
            return max(p.length_m, p.width_m) / 2.0 + clearance

        r_me = radius(me)
        ax = np.array([math.cos(tray.yaw_rad), math.sin(tray.yaw_rad)])
        ay = np.array([-ax[1], ax[0]])
        hx = max(tray.length_m / 2.0 - wall_m - r_me, 0.0)
        hy = max(tray.width_m / 2.0 - wall_m - r_me, 0.0)
        inside = []
        for sid, p in self.poses.items():
            if sid in (me.scene_id, tray.scene_id):
                continue
            d = np.array(p.xy) - np.array(tray.xy)
            if abs(float(d @ ax)) <= tray.length_m / 2.0 and abs(float(d @ ay)) <= tray.width_m / 2.0:
                inside.append(p)
        best: tuple[float, tuple[float, float]] | None = None
        for u in np.linspace(-hx, hx, 7):
            for v in np.linspace(-hy, hy, 5):
                x, y = (np.array(tray.xy) + u * ax + v * ay).tolist()
                if all(math.hypot(x - o.xy[0], y - o.xy[1]) > r_me + radius(o) for o in inside):
                    rank = u + 1e-3 * abs(v)
                    if best is None or rank < best[0]:
                        best = (rank, (float(x), float(y)))
        if best is None:
            log.warning("tray %s has no free spot for %s; placing it on top of what is there", tray_symbol, symbol)
            return tray.xy
        return best[1]
