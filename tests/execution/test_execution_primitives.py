"""Pose maths, targets from the scene, the primitives' fixed shape, and the safety layer."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plantorv.errors import ExecutionError, SafetyError
from plantorv.execution.motion import MotionConfig
from plantorv.execution.poses import TcpPose, matrix_to_rotvec, rotvec_to_matrix
from plantorv.execution.primitives import build
from plantorv.execution.safety import SafetyLimits
from plantorv.execution.targets import Belief, grasp_point, wrap_yaw
from plantorv.model.plan import MotionStep
from plantorv.model.scene import SceneObject
from plantorv.model.symbolic import Region, SymbolicState
from plantorv.sim.rig import default_rig
from plantorv.sim.world import World
from tests.execution.execfixtures import (
    FakeArm,
    block,
    scene_from_world,
    sort_plan,
    sort_world,
    tray,
    yaw_close,
)

RIG = default_rig(scale=0.5)


@settings(max_examples=60, deadline=None)
@given(u=st.floats(5, RIG.color.width - 5), v=st.floats(5, RIG.color.height - 5), depth=st.floats(0.3, 2.0))
def test_pixel_depth_to_base_and_back(u: float, v: float, depth: float) -> None:
    obj = SceneObject(id="o", tag="x", bbox=(0, 0, 1, 1), centroid_px=(u, v), grasp_px=(u, v), grasp_depth_mm=depth * 1000)
    p_base = grasp_point(obj, RIG)
    assert RIG.T_base_camera is not None
    p_cam = RIG.T_base_camera.inverse().apply(p_base)
    assert p_cam[2] == pytest.approx(depth, abs=1e-9)
    uv = RIG.color.project(p_cam[None])[0]
    assert uv == pytest.approx((u, v), abs=1e-6)


@settings(max_examples=80, deadline=None)
@given(rv=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)), angle=st.floats(0, math.pi))
def test_rotation_vector_round_trip_including_pi(rv: tuple[float, float, float], angle: float) -> None:
    axis = np.array(rv)
    if np.linalg.norm(axis) < 1e-3:
        axis = np.array([0.0, 0.0, 1.0])
    axis = axis / np.linalg.norm(axis)
    r = rotvec_to_matrix(axis * angle)
    assert rotvec_to_matrix(matrix_to_rotvec(r)) == pytest.approx(r, abs=1e-6)


@settings(max_examples=25, deadline=None)
@given(yaw=st.floats(-math.pi, math.pi), x=st.floats(0.2, 0.4), y=st.floats(-0.15, 0.15))
def test_yaw_from_mask_modulo_90_for_blocks(yaw: float, x: float, y: float) -> None:
    w = World()
    w.add(block("b", "red", x, y, yaw=yaw, size=0.05))
    scene = scene_from_world(w, RIG)
    pose = Belief.from_scene(scene, {}, SymbolicState()).pose_of("b")
    assert abs(wrap_yaw(pose.yaw_rad - yaw, math.pi / 2)) < 0.06
    # A near-square block keeps the yaw of its (slightly) longer side, folded by 180° only: its outline
    # must not turn by 90° between two looks (tray cells and clearance checks use it).
    assert -math.pi / 2 - 1e-9 <= pose.yaw_rad <= math.pi / 2 + 1e-9 and pose.length_m >= pose.width_m
    assert pose.top_m == pytest.approx((x, y, 0.05), abs=1e-6)
    assert pose.width_m == pytest.approx(0.05, abs=0.006)


def test_yaw_from_mask_modulo_180_for_bars() -> None:
    from plantorv.sim.objects import PALETTE, SimObject

    w = World()
    w.add(SimObject(id="bar", name="bar", kind="box", color="red", rgb=PALETTE["red"], size_m=(0.12, 0.03, 0.03), x=0.3, y=0.0, yaw=2.0))
    pose = Belief.from_scene(scene_from_world(w, RIG), {}, SymbolicState()).pose_of("bar")
    assert yaw_close(pose.yaw_rad, 2.0, math.pi)
    assert pose.width_m == pytest.approx(0.03, abs=0.006) and pose.length_m == pytest.approx(0.12, abs=0.01)


def test_pick_and_place_have_the_fixed_shape() -> None:
    w = sort_world()
    plan = sort_plan(w)
    belief = Belief.from_scene(scene_from_world(w), plan.symbols, plan.state)
    cfg = MotionConfig()
    start = TcpPose.top_down(0.25, 0.0, 0.25)
    pick = build(belief, MotionStep(kind="pick", object="b_red"), start, cfg)
    assert [wp.name for wp in pick.waypoints] == ["rise", "traverse", "open", "approach", "descend", "close", "retreat"]
    xyz = [wp.pose.position_m for wp in pick.waypoints if wp.pose is not None]
    rise, traverse, approach, descend, retreat = xyz
    assert rise[2] == traverse[2] == cfg.transit_z_m
    assert approach[:2] == pytest.approx(descend[:2]) and approach[2] - descend[2] == pytest.approx(cfg.approach_m)
    assert descend[2] == pytest.approx(0.04 - cfg.finger_depth_m, abs=1e-6)  # 40 mm block, fingers 15 mm below its top
    assert retreat == pytest.approx(approach)
    for wp in pick.waypoints:
        if wp.pose is not None:
            assert wp.pose.rotation[:, 2] == pytest.approx([0, 0, -1], abs=1e-9)  # tool straight down
    place = build(belief, MotionStep(kind="place", object="b_red", target="t_red", target_kind="tray"), pick.end_pose, cfg)
    assert [wp.name for wp in place.waypoints] == ["rise", "traverse", "approach", "descend", "open", "retreat"]
    d = place.waypoints[3].pose
    assert d is not None
    dx, dy = d.position_m[0] - 0.30, d.position_m[1] - 0.18  # the tray's centre
    assert abs(dx) <= 0.06 - 0.02 - 0.005 and abs(dy) <= 0.06 - 0.02 - 0.005  # fully inside, clear of the walls
    assert abs(wrap_yaw(place.yaw_rad - belief.pose_of("t_red").yaw_rad, math.pi / 2)) < 1e-9  # squared up with the tray
    assert "into tray t_red" in place.describe() and "moveL" in place.describe()


def test_place_on_block_region_and_table() -> None:
    w = World()
    for o in (block("a", "red", 0.25, 0.05), block("b", "blue", 0.30, -0.10), tray("t", "green", 0.3, 0.2)):
        w.add(o)
    state = SymbolicState(regions=(Region(symbol="mid", refs=("t",), center_m=(0.35, 0.0, 0.0)),))
    belief = Belief.from_scene(scene_from_world(w), {}, state)
    cfg = MotionConfig()
    start = TcpPose.top_down(0.25, 0.0, 0.25)
    on_b = build(belief, MotionStep(kind="place", object="a", target="b", target_kind="block"), start, cfg)
    assert on_b.place is not None and on_b.place.bottom_z == pytest.approx(0.04 + cfg.place_gap_m, abs=1e-6)
    region = build(belief, MotionStep(kind="place", object="a", target="mid", target_kind="region"), start, cfg)
    assert region.place is not None and (region.place.x, region.place.y) == (0.35, 0.0)
    table = build(belief, MotionStep(kind="place", object="a", target_kind="table"), start, cfg)
    assert table.place is not None
    for o in belief.poses.values():
        if o.scene_id != "a":
            assert math.hypot(table.place.x - o.xy[0], table.place.y - o.xy[1]) > 0.05
    with pytest.raises(ExecutionError, match="region 'nowhere'"):
        build(belief, MotionStep(kind="place", object="a", target="nowhere", target_kind="region"), start, cfg)
    with pytest.raises(ExecutionError, match="'ghost'"):
        build(belief, MotionStep(kind="pick", object="ghost"), start, cfg)


def test_object_wider_than_the_gripper_is_refused() -> None:
    w = World()
    w.add(block("big", "red", 0.3, 0.0, size=0.1))
    belief = Belief.from_scene(scene_from_world(w), {}, SymbolicState())
    with pytest.raises(ExecutionError, match="2F-85 opens to 85 mm"):
        build(belief, MotionStep(kind="pick", object="big"), TcpPose.top_down(0.25, 0, 0.25), MotionConfig())


@settings(max_examples=300, deadline=None)
@given(x=st.floats(-1.0, 1.0), y=st.floats(-1.0, 1.0), z=st.floats(-0.2, 0.9), tilt=st.floats(0, 1.2), yaw=st.floats(-3.2, 3.2))
def test_no_pose_outside_the_limits_reaches_a_backend(x: float, y: float, z: float, tilt: float, yaw: float) -> None:
    limits = SafetyLimits()
    arm = FakeArm.make()
    arm.setup()
    r = rotvec_to_matrix(np.array([0, 0, yaw])) @ np.diag([1.0, -1.0, -1.0]) @ rotvec_to_matrix(np.array([tilt, 0, 0]))
    pose = TcpPose.from_transform(__import__("plantorv.model.transform", fromlist=["Transform"]).Transform.from_rt(r, np.array([x, y, z])))
    inside = (all(lo <= v <= hi for v, lo, hi in zip((x, y, z), limits.workspace_min_m, limits.workspace_max_m, strict=True))
              and z >= limits.floor_z_m and limits.reach_min_m <= math.hypot(x, y) <= limits.reach_max_m
              and math.degrees(tilt) <= limits.tool_down_tolerance_deg)
    # A moveL is a straight line: from where the arm is, it must not cut the inner reach circle either.
    ax, ay = (float(v) for v in arm.tcp_pose().position_m[:2])
    dx, dy = x - ax, y - ay
    t = min(1.0, max(0.0, -(ax * dx + ay * dy) / (dx * dx + dy * dy))) if dx * dx + dy * dy > 1e-12 else 0.0
    inside = inside and (t == 0.0 or math.hypot(ax + t * dx, ay + t * dy) >= limits.reach_min_m)
    if inside:
        arm.move_l(pose, 0.1, 0.5)
        assert arm.backend_calls[-1] == ("move_l", pose)
    else:
        with pytest.raises(SafetyError, match="refused (target|moveL from)"):
            arm.move_l(pose, 0.1, 0.5)
        assert all(c[0] != "move_l" for c in arm.backend_calls)


def test_speed_is_clamped_and_bad_speeds_refused() -> None:
    arm = FakeArm.make()
    arm.setup()
    arm.move_l(TcpPose.top_down(0.3, 0, 0.2), 5.0, 50.0)
    assert "v=0.250 a=1.200" in arm.commands[-1]
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(SafetyError, match="refused speed"):
            arm.move_l(TcpPose.top_down(0.3, 0, 0.2), bad, 1.0)
    with pytest.raises(SafetyError, match="gripper width"):
        arm.gripper_move(0.2)


def test_commands_before_connect_are_refused() -> None:
    from plantorv.errors import RobotNotConnectedError

    arm = FakeArm.make()
    with pytest.raises(RobotNotConnectedError):
        arm.move_l(TcpPose.top_down(0.3, 0, 0.2), 0.1, 0.5)


def test_uncalibrated_scene_asks_for_calibration() -> None:
    w = World()
    w.add(block("b", "red", 0.3, 0.0))
    scene = scene_from_world(w)
    assert scene.rig is not None
    bare = scene.model_copy(update={
        "rig": scene.rig.with_base(None),
        "objects": tuple(o.model_copy(update={"position_base_m": None}) for o in scene.objects),
    })
    belief = Belief.from_scene(bare, {}, SymbolicState())
    with pytest.raises(ExecutionError, match="no usable position.*plantorv calibrate"):
        build(belief, MotionStep(kind="pick", object="b"), TcpPose.top_down(0.25, 0, 0.2), MotionConfig())
    with pytest.raises(ExecutionError, match="plantorv calibrate"):
        grasp_point(bare.objects[0], bare.rig)


def _bottle_world(*bottle_xy: tuple[float, float]) -> World:
    from plantorv.sim.objects import PALETTE, SimObject

    w = World()
    w.add(block("a", "red", 0.26, -0.15))
    w.add(block("b", "blue", 0.26, 0.15))
    for i, (x, y) in enumerate(bottle_xy):
        w.add(SimObject(id=f"bottle{i}", name="white bottle", kind="cylinder", color="white", rgb=PALETTE["white"],
                        size_m=(0.06, 0.06, 0.22), x=x, y=y))
    return w


def _traverse(w: World) -> tuple[list[tuple[float, float, float]], float, float]:
    """Pick b starting above a: the via and traverse positions, the tallest bottle top, the default height."""
    belief = Belief.from_scene(scene_from_world(w), {}, SymbolicState())
    cfg = MotionConfig()
    pick = build(belief, MotionStep(kind="pick", object="b"), TcpPose.top_down(0.26, -0.15, cfg.transit_z_m), cfg)
    legs = [tuple(float(v) for v in wp.pose.position_m) for wp in pick.waypoints if wp.name in ("via", "traverse") and wp.pose]
    tops = [p.top_m[2] for sid, p in belief.poses.items() if sid.startswith("bottle")]
    return legs, max(tops), cfg.transit_z_m  # type: ignore[return-value]


def test_a_traverse_goes_round_a_tall_object_in_its_path() -> None:
    legs, top, transit = _traverse(_bottle_world((0.26, 0.0)))
    assert len(legs) == 2 and legs[0][0] > 0.26 + 0.03 + 0.07  # one via, beside the bottle (on the far side)
    assert all(z == pytest.approx(transit) for _, _, z in legs)  # and the tool stays at the default height


def test_a_traverse_rises_over_a_row_of_tall_objects_it_cannot_go_round() -> None:
    legs, top, _ = _traverse(_bottle_world((0.19, 0.0), (0.26, 0.0), (0.33, 0.0), (0.40, 0.0)))
    assert len(legs) == 1 and legs[0][2] == pytest.approx(top + 0.03, abs=1e-6)  # fingertips 3 cm over the tops


def test_a_tall_object_off_the_path_changes_nothing() -> None:
    legs, _, transit = _traverse(_bottle_world((0.26, -0.35)))
    assert len(legs) == 1 and legs[0][2] == pytest.approx(transit)
