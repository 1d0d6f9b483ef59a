"""Where things are, in the robot base frame: grasp points, footprints and yaws from the scene.

A grasp comes from the scene's grasp pixel and depth (top-surface centre), deprojected through the
colour intrinsics and mapped by ``T_base_camera``; the footprint and its yaw are the scene's
(``footprint_m``, ``footprint_yaw_rad``: perception measures them), else the axis-aligned box.
:class:`Belief` keeps poses up to date while the plan runs (a block placed on another is found where it
was put, and a grasped object takes the width the gripper measured). Free spots and
grasp yaws with finger clearance are chosen in :mod:`plantorv.execution.placement`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution.robot import GRIPPER_MAX_WIDTH_M
from plantorv.geometry.grasping import ObjectPose, wrap_yaw, yaw_period  # noqa: F401  (shared with knowledge)
from plantorv.geometry.placing import ELONGATED_RATIO, GRIP_CLEARANCE_M, TRAY_WALL_M  # noqa: F401  (shared with knowledge)
from plantorv.logs import get_logger
from plantorv.model.rig import RGBDRig
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import SymbolicState

MIN_MEASURED_WIDTH_M = 0.005  # a closed gripper reading below this is "closed on nothing", not a size
log = get_logger("execution")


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


def _pixel_grasp(obj: SceneObject, rig: RGBDRig | None) -> bool:
    return obj.grasp_px is not None and bool(obj.grasp_depth_mm) and rig is not None and rig.T_base_camera is not None


def object_pose(obj: SceneObject, rig: RGBDRig | None, kind: str) -> ObjectPose:
    top = grasp_point(obj, rig)
    size = obj.size_m
    height = float(size[2]) if size is not None else float(max(top[2], 0.0))
    if kind == "tray" and size is not None and not _pixel_grasp(obj, rig) and obj.position_base_m is not None:
        top[2] = obj.position_base_m[2] - size[2] / 2.0 + TRAY_WALL_M  # the floor, not the rim
    long_cut, short_cut = obj.footprint_cut
    if obj.footprint_m is not None and obj.footprint_yaw_rad is not None:
        # Perception measured the footprint rectangle and its turn (grounding, or from the mask when the
        # scene came without one: plantorv.perception.footprints); execution reads it.
        yaw, length, width = obj.footprint_yaw_rad, float(max(obj.footprint_m)), float(min(obj.footprint_m))
    elif size is not None:
        yaw, length, width = 0.0, float(max(size[0], size[1])), float(min(size[0], size[1]))
        if size[1] > size[0]:
            yaw = math.pi / 2
        if obj.footprint_m is not None:  # no mask to turn it by: the sides are still right for the grip
            length, width = float(max(obj.footprint_m)), float(min(obj.footprint_m))
    else:
        yaw, length, width = 0.0, 0.0, 0.0
    if width > length:  # keep yaw along the longer side
        yaw, length, width = yaw + math.pi / 2, width, length
        long_cut, short_cut = short_cut, long_cut
    # A rectangle looks the same every 180°, a square every 90°. A near-square one keeps its long side's
    # yaw (folding it by 90° would turn its outline, which clearance checks and tray cells rely on);
    # choose_grasp still tries both pairs of faces, the smaller wrist turn first.
    period = math.pi / 2 if abs(length - width) < 1e-6 else math.pi
    return ObjectPose(obj.id, kind, (float(top[0]), float(top[1]), float(top[2])), wrap_yaw(yaw, period), width, length,
                      height, width_cut=short_cut, length_cut=long_cut)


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

    def __init__(self, poses: dict[str, ObjectPose], symbols: dict[str, str], state: SymbolicState, rig: RGBDRig | None = None) -> None:
        self.poses = dict(poses)  # scene id → pose
        self.symbols = dict(symbols)  # plan symbol → scene id
        self.state = state
        self.rig = rig
        self.problems: dict[str, str] = {}  # scene id → why it has no pose
        # scene id → tool yaw − object yaw of the current grasp (0 or 90°): what a place turns it by
        self.grasp_offsets: dict[str, float] = {}
        # TCP offset from the held object's centre along the tool x axis (a grasp slid along the faces).
        self.grasp_shifts: dict[str, float] = {}
        # scene id → how far below the held object's top the fingertips closed, when not the default
        # (a shallow grasp over a tray's rim)
        self.grasp_depths: dict[str, float] = {}
        # tray symbol → how many objects the plan puts into it: a tray that receives only one object
        # gets it in the middle, clear of the walls (easier to see again); otherwise cells leave room.
        self.tray_arrivals: dict[str, int] = {}
        # symbol → what the plan stacks on it: a block put down as a tower's base needs room for those too.
        self.stack_arrivals: dict[str, tuple[str, ...]] = {}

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
        belief = cls(poses, symbols or {o.symbol: o.scene_id for o in state.objects}, state, scene.rig)
        belief.problems = problems
        return belief

    def copy(self) -> Belief:
        """An independent belief to try an action's primitives on (poses are immutable values)."""
        b = Belief(self.poses, self.symbols, self.state, self.rig)
        b.problems, b.grasp_offsets = dict(self.problems), dict(self.grasp_offsets)
        b.grasp_shifts, b.grasp_depths = dict(self.grasp_shifts), dict(self.grasp_depths)
        b.tray_arrivals = dict(self.tray_arrivals)
        b.stack_arrivals = dict(self.stack_arrivals)
        return b

    def scene_id(self, symbol: str) -> str:
        return self.symbols.get(symbol, symbol)

    @property
    def names(self) -> dict[str, str]:
        """scene id → plan symbol: how errors name what is in the way."""
        return {sid: sym for sym, sid in self.symbols.items()}

    def pose_of(self, symbol: str) -> ObjectPose:
        sid = self.scene_id(symbol)
        if sid not in self.poses:
            why = self.problems.get(sid, "it is not in the scene; check that the plan was made for this scene")
            raise ExecutionError(f"plan object {symbol!r} (scene id {sid!r}) has no usable position: {why}")
        return self.poses[sid]

    def region(self, symbol: str) -> tuple[tuple[float, float], float]:
        """(centre in the base frame, radius) of a plan region."""
        for r in self.state.regions:
            if r.symbol == symbol:
                c = np.array(r.center_m, dtype=float)
                if self.state.frame == "camera":
                    if self.rig is None or self.rig.T_base_camera is None:
                        raise ExecutionError(f"plan region {symbol!r} is in the camera frame and the scene's rig has no T_base_camera; run plantorv calibrate")
                    c = self.rig.T_base_camera.apply(c)
                return (float(c[0]), float(c[1])), float(r.radius_m)
        raise ExecutionError(f"plan region {symbol!r} is not in the plan's state; re-plan for this scene")

    def region_center(self, symbol: str) -> tuple[float, float]:
        return self.region(symbol)[0]

    def measured_grip(self, symbol: str, width_m: float) -> bool:
        """Take the width the closed gripper reports as the held object's size across the fingers.

        The photo's estimate can be several millimetres off; the next place (and every later spot
        next to this object) then uses the measured size. Implausible readings are ignored.
        """
        sid = self.scene_id(symbol)
        p = self.poses.get(sid)
        if p is None or sid not in self.grasp_offsets:
            return False
        quarter = round(self.grasp_offsets[sid] / (math.pi / 2)) % 2 == 1
        estimate = p.length_m if quarter else p.width_m
        if not (width_m > MIN_MEASURED_WIDTH_M and 0.6 * estimate <= width_m <= 1.4 * estimate):
            return False
        if yaw_period(p.length_m, p.width_m) < math.pi:
            length = width = width_m  # near-square: the other pair of faces is the same
        elif quarter:
            length, width = width_m, p.width_m
        else:
            length, width = p.length_m, width_m
        self.poses[sid] = replace(p, length_m=length, width_m=width)
        return True

    def moved(self, symbol: str, x: float, y: float, bottom_z: float, yaw: float) -> None:
        sid = self.scene_id(symbol)
        self.poses[sid] = self.poses[sid].moved_to(x, y, bottom_z, yaw)
        self.grasp_offsets.pop(sid, None)
        self.grasp_shifts.pop(sid, None)
        self.grasp_depths.pop(sid, None)
