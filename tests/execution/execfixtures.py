"""Helpers for the execution tests: small sim worlds, scenes seen by a camera, and hand-built plans."""

from __future__ import annotations

import math

import cv2
import numpy as np

from plantorv.model.mask import RLEMask
from plantorv.model.plan import MotionStep, Ordering, Plan, PlanAction
from plantorv.model.rig import RGBDRig
from plantorv.model.scene import ImageSize, ObjectAttributes, Provenance, Scene, SceneObject
from plantorv.model.symbolic import Atom, ObjectSymbol, SymbolicState
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.rig import default_rig
from plantorv.sim.world import World


def block(oid: str, color: str, x: float, y: float, yaw: float = 0.0, size: float = 0.04) -> SimObject:
    return SimObject(id=oid, name=f"{color} block", kind="block", color=color, rgb=PALETTE[color], size_m=(size, size, size), x=x, y=y, yaw=yaw)


def tray(oid: str, color: str, x: float, y: float) -> SimObject:
    return SimObject(id=oid, name=f"{color} tray", kind="tray", color=color, rgb=PALETTE[color], size_m=(0.12, 0.12, 0.03), x=x, y=y)


def full_tray_world() -> World:
    """A red tray ``t`` holding three blue blocks (no room for a fourth) and a red block ``b`` on the table."""
    w = World(name="full")
    w.add(SimObject(id="t", name="red tray", kind="tray", color="red", rgb=PALETTE["red"], size_m=(0.16, 0.12, 0.04), x=0.32, y=0.15))
    for i, du in enumerate((-0.05, 0.0, 0.05)):
        w.add(block(f"in{i}", "blue", 0.32 + du, 0.15))
    w.add(block("b", "red", 0.25, -0.05))
    return w


def sort_world() -> World:
    w = World(name="sort")
    for o in (tray("t_red", "red", 0.30, 0.18), tray("t_blue", "blue", 0.30, -0.18),
              block("b_red", "red", 0.25, 0.02, yaw=0.3), block("b_blue", "blue", 0.35, -0.03, yaw=-0.5)):
        w.add(o)
    return w


def small_rig() -> RGBDRig:
    return default_rig(scale=0.25)


def scene_from_world(world: World, rig: RGBDRig | None = None, source: str = "", footprint: bool = False,
                     mask_grow_px: int = 0) -> Scene:
    """What a perfect perception would write: grasp pixels + depths, top-face masks, base positions,
    axis-aligned sizes (as perception reports them) and, with ``footprint``, the footprint sides.
    ``mask_grow_px`` dilates the masks the way visible side faces widen a real silhouette."""
    rig = rig or small_rig()
    assert rig.T_base_camera is not None
    cam = rig.color
    t_cam_base = rig.T_base_camera.inverse()
    objs = []
    for o in world.placed:
        top = o.top_center()
        p_cam = t_cam_base.apply(top)
        uv = cam.project(p_cam[None])[0]
        corners = o.footprint().corners()
        top_z = o.surface_z if o.kind != "tray" else o.top_z
        poly = cam.project(t_cam_base.apply(np.c_[corners, np.full(4, top_z)]))
        mask = np.zeros((cam.height, cam.width), np.uint8)
        cv2.fillPoly(mask, [np.round(poly).astype(np.int32)], 1)
        if mask_grow_px:
            mask = np.asarray(cv2.dilate(mask, np.ones((2 * mask_grow_px + 1,) * 2, np.uint8)), dtype=np.uint8)
        x, y, w_, h_ = cv2.boundingRect(np.round(poly).astype(np.int32))
        objs.append(SceneObject(
            id=o.id, tag=o.name, attributes=ObjectAttributes(color=o.color, shape=o.kind), bbox=(x, y, w_, h_), centroid_px=(float(uv[0]), float(uv[1])),
            depth_mm=float(p_cam[2] * 1000), depth_method="ground-truth", grasp_px=(float(uv[0]), float(uv[1])),
            grasp_depth_mm=float(p_cam[2] * 1000), position_base_m=(o.x, o.y, o.z + o.height / 2),
            size_m=tuple(float(v) for v in np.r_[o.aabb()[1][:2] - o.aabb()[0][:2], o.height]),  # type: ignore[arg-type]
            footprint_m=(max(o.size_m[:2]), min(o.size_m[:2])) if footprint else None, mask=RLEMask.encode(mask),
        ))
    from plantorv.perception.footprints import complete_footprints

    # Perfect perception measures each turn too (from the mask here, as for any scene that comes without one).
    return complete_footprints(Scene(image_size=ImageSize(width=cam.width, height=cam.height), rig=rig, objects=tuple(objs),
                                     provenance=Provenance(source=source)))


def symbolic(world: World) -> SymbolicState:
    objs = tuple(ObjectSymbol(symbol=o.id, scene_id=o.id, type=o.kind, graspable=o.kind != "tray") for o in world.placed)
    atoms = []
    for o in world.placed:
        if o.kind == "tray":
            continue
        atoms.append(Atom(predicate="on_table", args=(o.id,)) if o.support == "table" else Atom(predicate="on", args=(o.id, o.support)))
        if not world.children(o.id):
            atoms.append(Atom(predicate="clear", args=(o.id,)))
    return SymbolicState(objects=objs, atoms=tuple(atoms))


def move_to_tray(index: int, obj: str, dest: str, start: float, arm: str | None = None, duration: float = 5.0) -> PlanAction:
    return PlanAction(
        index=index, name="move_to_tray", parameters=(obj, dest), start=start, duration=duration, arm=arm,
        steps=(MotionStep(kind="pick", object=obj), MotionStep(kind="place", object=obj, target=dest, target_kind="tray")),
        at_start=(Atom(predicate="on_table", args=(obj,)), Atom(predicate="clear", args=(obj,))),
        start_del=(Atom(predicate="on_table", args=(obj,)),),
        end_add=(Atom(predicate="in", args=(obj, dest)),),
    )


def sort_plan(world: World) -> Plan:
    actions = (move_to_tray(0, "b_red", "t_red", 0.0), move_to_tray(1, "b_blue", "t_blue", 5.0))
    return Plan(domain="tray-sorting", actions=actions, orderings=(Ordering(before=0, after=1, reason="resource"),),
                state=symbolic(world), symbols={o.id: o.id for o in world.objects},
                goal=(Atom(predicate="in", args=("b_red", "t_red")), Atom(predicate="in", args=("b_blue", "t_blue"))))




def yaw_close(a: float, b: float, period: float) -> bool:
    d = math.fmod(abs(a - b), period)
    return min(d, period - d) < 0.05


class FakeArm:
    """Builds a minimal in-memory Robot backend (records protected calls; motions take ``polls`` polls)."""

    @staticmethod
    def make(polls: int = 1, hang: bool = False, detect: bool = True):  # type: ignore[no-untyped-def]
        from plantorv.execution.poses import TcpPose
        from plantorv.execution.robot import GripperState, Robot

        class _Arm(Robot):
            name = "fake"
            simulated = True

            def __init__(self) -> None:
                super().__init__()
                self.backend_calls: list[tuple[str, object]] = []
                self.now = 0.0
                self.pending = 0
                self.pose = TcpPose.top_down(0.25, 0.0, 0.25)
                self.width = 0.085

            def _connect(self) -> None:
                self.backend_calls.append(("connect", None))

            def _close(self) -> None:
                self.backend_calls.append(("close", None))

            def _move_l(self, pose, speed, accel):  # type: ignore[no-untyped-def]
                self.backend_calls.append(("move_l", pose))
                self.pose, self.pending = pose, polls

            def _gripper_move(self, width_m, speed, force):  # type: ignore[no-untyped-def]
                self.backend_calls.append(("gripper", width_m))
                self.width = width_m

            def _stop(self) -> None:
                self.backend_calls.append(("stop", None))

            def _motion_done(self) -> bool:
                if hang:
                    return False
                self.pending -= 1
                return self.pending <= 0

            def _gripper_state(self) -> GripperState:
                return GripperState(moving=False, object_detected=detect and self.width < 0.01, width_m=self.width)

            def _tcp_pose(self) -> TcpPose:
                return self.pose

            def clock(self) -> float:
                return self.now

            def advance(self, dt: float) -> None:
                self.now += dt

        return _Arm()
