"""Free place spots (regions, trays, table) and grasp yaws with 2F-85 finger clearance, on the sim."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plantorv.errors import ExecutionError
from plantorv.execution.motion import MotionConfig
from plantorv.execution.poses import TcpPose
from plantorv.execution.primitives import build
from plantorv.execution.runner import dry_run, execute_plan
from plantorv.execution.sim_robot import SimRobot
from plantorv.execution.targets import Belief, object_pose
from plantorv.model.plan import MotionStep, Plan, PlanAction
from plantorv.model.scene import SceneObject
from plantorv.model.symbolic import Atom, Region, SymbolicState
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.scenes import load_world
from plantorv.sim.world import World
from tests.execution.execfixtures import (
    block,
    full_tray_world,
    move_to_tray,
    scene_from_world,
    symbolic,
    tray,
)


def _move(index: int, obj: str, target: str, kind: str, start: float = 0.0) -> PlanAction:
    return PlanAction(index=index, name=f"put_{kind}", parameters=(obj, target), start=start, duration=5.0,
                      steps=(MotionStep(kind="pick", object=obj), MotionStep(kind="place", object=obj, target=target, target_kind=kind)))  # type: ignore[arg-type]


def _no_motion(robot: SimRobot) -> bool:
    return not any(c.startswith("moveL") for c in robot.commands)


def _tower_plan(w: World, radius: float, center: tuple[float, float] = (0.32, 0.0)) -> Plan:
    region = Region(symbol="between", refs=("red_tray", "blue_tray"), center_m=(*center, 0.0), radius_m=radius)
    state = symbolic(w).model_copy(update={"regions": (region,)})
    return Plan(domain="tower", actions=(_move(0, "orange_block", "between", "region"),), state=state)


def test_region_place_avoids_the_block_already_at_its_centre() -> None:
    w = load_world("sim:demo:tower")  # the red block stands at the centre of the gap between the trays
    robot = SimRobot(w)
    report = execute_plan(_tower_plan(w, 0.1), scene_from_world(w), robot, speed=0.25)
    assert report.success, report.summary()
    o, r = w.get("orange_block"), w.get("red_block")
    assert o.support == "table" and math.hypot(o.x - 0.32, o.y) <= 0.1
    assert not o.footprint().overlaps(r.footprint(), clearance=0.003)
    assert w.problems() == []


def test_region_without_room_fails_before_any_motion() -> None:
    w = load_world("sim:demo:tower")
    robot = SimRobot(w)
    report = execute_plan(_tower_plan(w, 0.015, center=(0.33, 0.0)), scene_from_world(w), robot, speed=0.25)
    assert not report.success
    assert "region 'between' has no free spot for 'orange_block'" in (report.reason or "")
    assert "red_block" in (report.reason or "")
    assert _no_motion(robot) and w.get("orange_block").support == "red_tray"


def test_region_place_target_is_deterministic_and_inside_the_region() -> None:
    w = load_world("sim:demo:tower")
    plan = _tower_plan(w, 0.1)
    a = dry_run(plan, scene_from_world(w))[0][1][1].place
    b = dry_run(plan, scene_from_world(w))[0][1][1].place
    assert a is not None and a == b and math.hypot(a.x - 0.32, a.y) <= 0.1


def test_tray_with_a_block_at_its_centre_gets_a_free_spot_and_both_stay_graspable() -> None:
    w = load_world("sim:demo:trays")  # blue_block_2 sits at the centre of the red tray
    plan = Plan(domain="trays", state=symbolic(w), actions=(
        move_to_tray(0, "red_block", "red_tray", 0.0),
        _move(1, "blue_block_2", "blue_tray", "tray", 5.0),
    ))
    robot = SimRobot(w)
    # Silhouettes wider than the blocks (as a camera sees their sides): the sizes must still fit two.
    report = execute_plan(plan, scene_from_world(w, mask_grow_px=2), robot, speed=0.25)
    assert report.success, report.summary()
    assert w.get("red_block").support == "red_tray" and w.get("blue_block_2").support == "blue_tray"
    assert w.problems() == []


def test_full_tray_fails_before_any_motion_naming_what_is_in_it() -> None:
    w = full_tray_world()
    robot = SimRobot(w)
    plan = Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "b", "t", 0.0),))
    report = execute_plan(plan, scene_from_world(w), robot, speed=0.25)
    assert not report.success
    assert "tray t has no free spot for b (occupied by in0, in1, in2)" in (report.reason or "")
    assert _no_motion(robot) and w.get("b").support == "table"


def test_grasp_turns_the_fingers_away_from_close_neighbours() -> None:
    w = World(name="neighbours")
    w.add(block("a", "red", 0.30, 0.0))
    w.add(block("n1", "blue", 0.30, 0.052))  # 12 mm gaps either side along y: fingers at yaw 0 hit them
    w.add(block("n2", "blue", 0.30, -0.052))
    w.add(tray("t", "red", 0.30, -0.20))
    scene = scene_from_world(w)
    pick = build(Belief.from_scene(scene, {}, SymbolicState()), MotionStep(kind="pick", object="a"),
                 TcpPose.top_down(0.25, 0, 0.2), MotionConfig())
    assert abs(abs(math.remainder(pick.yaw_rad, math.pi)) - math.pi / 2) < 0.1  # closes along x
    robot = SimRobot(w)
    report = execute_plan(Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0),)), scene, robot, speed=0.25)
    assert report.success, report.summary()
    assert w.get("a").support == "t" and w.problems() == []


def test_grasp_with_no_clear_yaw_fails_before_motion_naming_the_obstacle() -> None:
    w = World(name="boxed-in")
    w.add(block("a", "red", 0.30, 0.0))
    for i, (dx, dy) in enumerate(((0.052, 0), (-0.052, 0), (0, 0.052), (0, -0.052))):
        w.add(block(f"n{i}", "blue", 0.30 + dx, dy))
    w.add(tray("t", "red", 0.30, -0.20))
    with pytest.raises(ExecutionError, match=r"no clear grasp for 'a'.*'n\d'"):
        build(Belief.from_scene(scene_from_world(w), {}, SymbolicState()), MotionStep(kind="pick", object="a"),
              TcpPose.top_down(0.25, 0, 0.2), MotionConfig())
    robot = SimRobot(w)
    report = execute_plan(Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0),)), scene_from_world(w), robot, speed=0.25)
    assert not report.success and "no clear grasp for 'a'" in (report.reason or "") and _no_motion(robot)


def test_footprint_sides_set_the_grip_width_and_none_falls_back() -> None:
    # A 50×30 mm box turned 45°: its axis-aligned size overstates the width the fingers close around.
    base = SceneObject(id="o", tag="box", bbox=(0, 0, 1, 1), centroid_px=(0, 0), position_base_m=(0.3, 0.0, 0.015),
                       size_m=(0.057, 0.057, 0.03))
    with_fp = object_pose(base.model_copy(update={"footprint_m": (0.05, 0.03)}), None, "box")
    assert with_fp.width_m == pytest.approx(0.03) and with_fp.length_m == pytest.approx(0.05)
    without = object_pose(base, None, "box")
    assert without.width_m == pytest.approx(0.057)


def test_turned_blocks_width_comes_from_the_axis_aligned_size_and_mask_yaw() -> None:
    w = World()
    w.add(block("b", "red", 0.3, 0.0, yaw=0.5, size=0.045))
    pose = Belief.from_scene(scene_from_world(w), {}, SymbolicState()).pose_of("b")
    assert pose.width_m == pytest.approx(0.045, abs=0.004) and pose.length_m == pytest.approx(0.045, abs=0.004)


@pytest.mark.parametrize("gap", [0.047, 0.052])
def test_place_on_a_block_checks_the_opening_fingers(gap: float) -> None:
    # Walls either side at ``gap``: at 47 mm no place on the block frees the fingers; at 52 mm one 5 mm
    # off its centre does.
    w = World(name="stack")
    w.add(block("low", "red", 0.30, 0.0))
    w.add(SimObject(id="wall", name="grey box", kind="box", color="grey", rgb=PALETTE["grey"], size_m=(0.03, 0.03, 0.12),
                    x=0.30, y=gap))
    w.add(SimObject(id="wall2", name="grey box", kind="box", color="grey", rgb=PALETTE["grey"], size_m=(0.03, 0.03, 0.12),
                    x=0.30 + gap, y=0.0))
    w.add(block("up", "blue", 0.22, -0.10))
    belief = Belief.from_scene(scene_from_world(w), {}, SymbolicState())
    cfg = MotionConfig()
    pick = build(belief, MotionStep(kind="pick", object="up"), TcpPose.top_down(0.25, 0, 0.2), cfg)
    place = MotionStep(kind="place", object="up", target="low", target_kind="block")
    state = symbolic(w).model_copy(update={"atoms": (Atom(predicate="clear", args=("low",)),)})
    robot = SimRobot(w)
    plan = Plan(domain="d", state=state, actions=(_move(0, "up", "low", "block"),))
    if gap < 0.05:
        with pytest.raises(ExecutionError, match=r"cannot place 'up' on top of low.*'wall"):
            build(belief, place, pick.end_pose, cfg)
        report = execute_plan(plan, scene_from_world(w), robot, speed=0.25)
        assert not report.success and _no_motion(robot)
        return
    spot = build(belief, place, pick.end_pose, cfg).place
    assert spot is not None and 0.004 < math.hypot(spot.x - 0.30, spot.y) < 0.0055
    report = execute_plan(plan, scene_from_world(w), robot, speed=0.25)
    assert report.success and w.get("up").support == "low"


# Only the measured case: tray slots now space objects by whole cells, so a 9 mm size error no longer
# makes the photo-only placement collide (it did with first-fit from the wall).
@pytest.mark.parametrize("measure", [True])
def test_measured_grip_width_corrects_an_underestimated_size(measure: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    w = World(name="under")
    w.add(SimObject(id="t", name="red tray", kind="tray", color="red", rgb=PALETTE["red"], size_m=(0.16, 0.12, 0.04), x=0.32, y=0.15))
    w.add(block("a", "red", 0.22, -0.05))
    w.add(block("b", "red", 0.30, -0.10))
    scene = scene_from_world(w)  # both 40 mm blocks seen as 31 mm ones
    scene = scene.model_copy(update={"objects": tuple(
        o.model_copy(update={"footprint_m": (0.031, 0.031)}) if o.id in ("a", "b") else o for o in scene.objects)})
    if not measure:
        monkeypatch.setattr(Belief, "measured_grip", lambda self, symbol, width_m: False)
    plan = Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0), move_to_tray(1, "b", "t", 5.0)))
    report = execute_plan(plan, scene, SimRobot(w), speed=0.25)
    if measure:
        assert report.success, report.summary()
        assert w.get("a").support == "t" and w.get("b").support == "t" and w.problems() == []
    else:  # the photo's sizes alone put b down on the edge of a
        assert not report.success and "cannot rest there" in (report.reason or "")


def test_region_in_the_camera_frame_is_mapped_to_the_base() -> None:
    w = load_world("sim:demo:tower")
    scene = scene_from_world(w)
    assert scene.rig is not None and scene.rig.T_base_camera is not None
    c_cam = scene.rig.T_base_camera.inverse().apply(__import__("numpy").array([0.32, 0.0, 0.0]))
    region = Region(symbol="between", refs=("red_tray", "blue_tray"), center_m=tuple(float(v) for v in c_cam), radius_m=0.1)  # type: ignore[arg-type]
    belief = Belief.from_scene(scene, {}, SymbolicState(regions=(region,), frame="camera"))
    (x, y), r = belief.region("between")
    assert (x, y) == pytest.approx((0.32, 0.0), abs=1e-9) and r == 0.1
    bare = Belief.from_scene(scene.model_copy(update={"rig": scene.rig.with_base(None)}), {}, SymbolicState(regions=(region,), frame="camera"))
    with pytest.raises(ExecutionError, match="camera frame.*plantorv calibrate"):
        bare.region("between")


@settings(max_examples=20, deadline=None)
@given(n=st.integers(0, 2), us=st.lists(st.floats(-0.05, 0.05), min_size=2, max_size=2),
       yaws=st.lists(st.floats(-0.4, 0.4), min_size=3, max_size=3), grow=st.integers(0, 1))
def test_tray_spots_leave_room_for_the_object_and_the_fingers_in_the_true_world(n: int, us: list[float], yaws: list[float], grow: int) -> None:
    from plantorv.execution.clearance import finger_footprints

    w = World(name="prop")
    w.add(SimObject(id="t", name="red tray", kind="tray", color="red", rgb=PALETTE["red"], size_m=(0.16, 0.12, 0.04), x=0.32, y=0.15, yaw=yaws[2]))
    placed = 0
    for i in range(n):
        try:
            w.add(block(f"in{i}", "blue", 0.32 + us[i] * math.cos(yaws[2]), 0.15 + us[i] * math.sin(yaws[2]), yaw=yaws[i]))
            placed += 1
        except Exception:  # noqa: BLE001 - overlapping draws are simply skipped
            continue
    w.add(block("b", "red", 0.24, -0.06, yaw=yaws[0]))
    belief = Belief.from_scene(scene_from_world(w, mask_grow_px=grow), {}, SymbolicState())
    cfg = MotionConfig()
    try:
        pick = build(belief, MotionStep(kind="pick", object="b"), TcpPose.top_down(0.25, 0, 0.2), cfg)
        place = build(belief, MotionStep(kind="place", object="b", target="t", target_kind="tray"), pick.end_pose, cfg)
    except ExecutionError as exc:
        assert placed == 2 and "has no free spot for b (occupied by" in str(exc)
        return
    assert place.place is not None
    true_b = w.get("b")
    obj_yaw = true_b.yaw + (place.yaw_rad - pick.yaw_rad)  # the object turns with the tool
    moved = w.move("b", place.place.x, place.place.y, obj_yaw)
    assert moved.support == "t" and w.problems() == []
    opening = next(wp.width_m for wp in place.waypoints if wp.kind == "release")
    assert opening is not None
    for f in finger_footprints(place.place.x, place.place.y, place.yaw_rad, 0.02, opening / 2):
        for o in w.placed:
            if o.id.startswith("in"):
                assert not f.overlaps(o.footprint()), f"finger would touch {o.id}"


def test_objects_placed_in_a_tray_stand_in_separate_cells() -> None:
    w = World(name="cells")
    w.add(SimObject(id="t", name="blue tray", kind="tray", color="blue", rgb=PALETTE["blue"], size_m=(0.16, 0.12, 0.04), x=0.32, y=0.15))
    w.add(block("a", "blue", 0.22, -0.05))
    w.add(block("b", "blue", 0.30, -0.10))
    plan = Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0), move_to_tray(1, "b", "t", 5.0)))
    report = execute_plan(plan, scene_from_world(w), SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    a, b = w.get("a"), w.get("b")
    gap = math.hypot(a.x - b.x, a.y - b.y) - 0.04
    assert gap > 0.025  # well apart, so a later photo separates them; not pushed against each other
    assert a.support == "t" and b.support == "t" and w.problems() == []


def test_traverse_passes_over_a_tall_bottle() -> None:
    w = World(name="tall")
    w.add(SimObject(id="t", name="blue tray", kind="tray", color="blue", rgb=PALETTE["blue"], size_m=(0.16, 0.12, 0.04), x=0.32, y=0.15))
    w.add(block("a", "blue", 0.30, -0.12))
    w.add(SimObject(id="bottle", name="brown bottle", kind="cylinder", color="brown", rgb=PALETTE["brown"],
                    size_m=(0.06, 0.06, 0.20), x=0.31, y=0.0))
    belief = Belief.from_scene(scene_from_world(w), {}, SymbolicState())
    cfg = MotionConfig()
    pick = build(belief, MotionStep(kind="pick", object="a"), TcpPose.top_down(0.25, 0, 0.2), cfg)
    place = build(belief, MotionStep(kind="place", object="a", target="t", target_kind="tray"), pick.end_pose, cfg)
    traverse = [wp for wp in place.waypoints if wp.name == "traverse"][0]
    assert traverse.pose is not None
    # over the 20 cm bottle, with the carried 4 cm block hanging below the fingertips
    assert float(traverse.pose.position_m[2]) >= 0.20 + 0.02 + 0.02
    report = execute_plan(Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0),)),
                          scene_from_world(w), SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    assert w.get("a").support == "t"


def test_a_grasp_slides_along_the_faces_when_centred_fingers_would_touch_a_neighbour() -> None:
    # Neighbours off two corners of a 6 cm block: centred fingers hit one at either yaw; slid 16 mm along
    # the faces they clear both. The object must still land where the place step meant it to.
    w = World(name="corners")
    w.add(block("a", "red", 0.30, 0.0, size=0.06))
    w.add(block("n1", "blue", 0.335, 0.077, size=0.06))
    w.add(block("n2", "blue", 0.377, -0.035, size=0.06))
    w.add(tray("t", "red", 0.30, -0.20))
    scene = scene_from_world(w)
    belief = Belief.from_scene(scene, {}, SymbolicState())
    pick = build(belief, MotionStep(kind="pick", object="a"), TcpPose.top_down(0.25, 0, 0.2), MotionConfig())
    descend = next(wp.pose for wp in pick.waypoints if wp.name == "descend")
    assert descend is not None
    assert math.hypot(descend.position_m[0] - 0.30, descend.position_m[1]) > 0.005  # slid off the centre
    assert belief.grasp_shifts["a"] != 0.0
    robot = SimRobot(w)
    report = execute_plan(Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0),)), scene, robot, speed=0.25)
    assert report.success, report.summary()
    a, t = w.get("a"), w.get("t")
    assert a.support == "t" and w.problems() == []
    assert math.hypot(a.x - t.x, a.y - t.y) < 0.004  # a single arrival goes to the tray's centre


def test_the_fingers_open_above_the_target_not_beside_a_bottle_at_the_start() -> None:
    # Soak seed 1036: a bottle stood 6 cm from the arm's start pose, and opening the gripper there spread a
    # finger into it (protective stop before the first move).
    w = World(name="bottle-at-home")
    probe = SimRobot(World(name="probe"))
    probe.setup()
    start = probe.tcp_pose().position_m
    probe.close()
    robot = SimRobot(w)
    w.add(SimObject(id="bottle", name="white bottle", kind="cylinder", color="white", rgb=PALETTE["white"],
                    size_m=(0.056, 0.056, 0.16), x=0.203, y=0.114))
    w.add(block("a", "red", 0.33, -0.10))
    w.add(tray("t", "red", 0.30, -0.25))
    report = execute_plan(Plan(domain="d", state=symbolic(w), actions=(move_to_tray(0, "a", "t", 0.0),)), scene_from_world(w), robot, speed=0.25)
    assert report.success, report.summary()
    assert math.hypot(start[0] - 0.203, start[1] - 0.114) < 0.08  # the start pose is next to the bottle
    first_grip = next(i for i, c in enumerate(robot.commands) if c.startswith("gripper"))
    assert first_grip > 0 and robot.commands[first_grip - 1].startswith("moveL")  # moved away before opening
    assert robot.commands[0].startswith("moveL")


def test_a_block_put_aside_goes_where_the_arm_can_later_lift_it_onto_a_tower() -> None:
    # Random world 40037: a block unstacked near the edge of reach was put down beside where it stood,
    # 0.41 m out, where the UR3 cannot lift it to a tower's height afterwards.
    w = World(name="aside")
    w.add(block("a", "yellow", 0.15, -0.39, size=0.05))
    w.add(block("b", "pink", 0.15, -0.39, size=0.04))
    w.add(block("c", "purple", 0.25, 0.10, size=0.05))
    assert w.get("b").support == "a"
    cfg = MotionConfig()
    plan = Plan(domain="stacking", actions=(_move(0, "b", "", "table"),), state=symbolic(w))
    report = execute_plan(plan, scene_from_world(w), SimRobot(w), speed=0.25, motion=cfg)
    assert report.success, report.summary()
    b = w.get("b")
    assert b.support == "table" and math.hypot(b.x, b.y) <= cfg.stack_reach_m + 1e-6
    assert math.hypot(b.x - 0.15, b.y + 0.39) < 0.12  # still near where it was


def test_a_block_put_down_as_a_towers_base_gets_room_for_what_goes_on_it() -> None:
    w = World(name="posts")
    w.add(block("p", "red", 0.30, 0.0, size=0.03))
    for dx, dy in ((0.065, 0.0), (-0.065, 0.0), (0.0, 0.065), (0.0, -0.065)):  # room for p's fingers, not for x's
        w.add(SimObject(id=f"post{dx}{dy}", name="grey box", kind="box", color="grey", rgb=PALETTE["grey"],
                        size_m=(0.04, 0.04, 0.15), x=0.30 + dx, y=dy))
    w.add(block("x", "blue", 0.22, -0.18, size=0.06))
    put_down = PlanAction(index=0, name="pick_up_put_down", parameters=("arm1", "p"), start=0.0, duration=5.0,
                          steps=(MotionStep(kind="pick", object="p"), MotionStep(kind="place", object="p", target_kind="table")))
    stack = PlanAction(index=1, name="stack", parameters=("arm1", "x", "p"), start=5.1, duration=5.0,
                       steps=(MotionStep(kind="pick", object="x"), MotionStep(kind="place", object="x", target="p", target_kind="block")))
    steps = dry_run(Plan(domain="d", state=symbolic(w), actions=(put_down, stack)), scene_from_world(w))
    spot = steps[0][1][1].place
    assert spot is not None and math.hypot(spot.x - 0.30, spot.y) > 0.05  # not back between the posts
    on_top = steps[1][1][1].place
    assert on_top is not None and math.hypot(on_top.x - spot.x, on_top.y - spot.y) < 0.005
    alone = dry_run(Plan(domain="d", state=symbolic(w), actions=(put_down,)), scene_from_world(w))[0][1][1].place
    assert alone is not None and math.hypot(alone.x - 0.30, alone.y) < 0.02  # with nothing to carry it goes back


def test_a_tray_spot_the_arm_cannot_reach_gives_way_to_the_next_one(monkeypatch: pytest.MonkeyPatch) -> None:
    """A tray at the edge of the envelope, its first cell behind a traverse lifted over a bottle: the place
    takes the next cell the UR3 reaches instead of a spot that would be refused at execution."""
    from plantorv.execution import primitives

    w = World()
    w.add(SimObject(id="t", name="red tray", kind="tray", color="red", rgb=PALETTE["red"], size_m=(0.16, 0.12, 0.04),
                    x=0.0, y=0.44, yaw=math.pi / 2))
    w.add(block("b", "red", 0.25, -0.05))
    w.add(SimObject(id="bot", name="brown bottle", kind="cylinder", color="brown", rgb=PALETTE["brown"],
                    size_m=(0.06, 0.06, 0.19), x=0.22, y=0.17))
    belief = Belief.from_scene(scene_from_world(w), {}, symbolic(w))
    cfg = MotionConfig()
    pick = build(belief, MotionStep(kind="pick", object="b"), TcpPose.top_down(0.25, 0, 0.2), cfg)
    step = MotionStep(kind="place", object="b", target="t", target_kind="tray")
    checked = build(belief.copy(), step, pick.end_pose, cfg)
    assert primitives.reachable(checked.waypoints, cfg)
    with monkeypatch.context() as m:  # the same search without the reach check: its first spot is out of reach
        m.setattr(primitives, "reachable", lambda wps, cfg: True)
        first = build(belief.copy(), step, pick.end_pose, cfg)
    assert not primitives.reachable(first.waypoints, cfg)
    assert checked.place is not None and first.place is not None
    assert math.dist((checked.place.x, checked.place.y), (first.place.x, first.place.y)) > 0.005
    tray_xy = (0.0, 0.44)
    assert math.dist((checked.place.x, checked.place.y), tray_xy) < 0.06  # still in the tray


def _stack(index: int, obj: str, lower: str) -> PlanAction:
    return PlanAction(index=index, name="stack", parameters=("arm1", obj, lower), start=5.1 * index, duration=5.0,
                      steps=(MotionStep(kind="pick", object=obj), MotionStep(kind="place", object=obj, target=lower, target_kind="block")))


def test_a_towers_base_gets_room_for_a_wider_block_two_levels_up() -> None:
    # Seed 5052 of the varied soak: the base had room for the block on it, not for the wider one above.
    w = World(name="posts2")
    w.add(block("p", "red", 0.30, 0.0, size=0.03))
    for dx, dy in ((0.065, 0.0), (-0.065, 0.0), (0.0, 0.065), (0.0, -0.065)):
        w.add(SimObject(id=f"post{dx}{dy}", name="grey box", kind="box", color="grey", rgb=PALETTE["grey"],
                        size_m=(0.04, 0.04, 0.15), x=0.30 + dx, y=dy))
    w.add(block("m", "green", 0.22, 0.18, size=0.03))
    w.add(block("x", "blue", 0.22, -0.18, size=0.06))
    put_down = PlanAction(index=0, name="pick_up_put_down", parameters=("arm1", "p"), start=0.0, duration=5.0,
                          steps=(MotionStep(kind="pick", object="p"), MotionStep(kind="place", object="p", target_kind="table")))
    plan = Plan(domain="d", state=symbolic(w), actions=(put_down, _stack(1, "m", "p"), _stack(2, "x", "m")))
    steps = dry_run(plan, scene_from_world(w))
    spot = steps[0][1][1].place
    assert spot is not None and math.hypot(spot.x - 0.30, spot.y) > 0.05  # not back between the posts
    report = execute_plan(plan, scene_from_world(w), SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    assert w.support_chain("x") == ["x", "m", "p"]


def test_a_block_put_aside_keeps_clear_of_a_tower_still_to_come() -> None:
    # Seed 5052: one block was put down, then another beside it, then a wide block could not go onto the
    # first: the second stood where its fingers had to open.
    w = World(name="aside2")
    w.add(block("a", "red", 0.30, 0.0, size=0.03))
    w.add(block("b", "yellow", 0.30, 0.0, size=0.03))  # on a
    w.add(block("c", "green", 0.34, 0.0, size=0.03))
    w.add(block("d", "black", 0.34, 0.0, size=0.03))  # on c
    w.add(block("x", "blue", 0.22, -0.20, size=0.06))
    assert w.get("b").support == "a" and w.get("d").support == "c"

    def aside(i: int, o: str) -> PlanAction:
        return PlanAction(index=i, name="unstack_put_down", parameters=("arm1", o), start=5.1 * i, duration=5.0,
                          steps=(MotionStep(kind="pick", object=o), MotionStep(kind="place", object=o, target_kind="table")))

    plan = Plan(domain="d", state=symbolic(w), actions=(aside(0, "b"), aside(1, "d"), _stack(2, "x", "b")))
    report = execute_plan(plan, scene_from_world(w), SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    assert w.get("x").support == "b"


def test_a_cylinder_measured_far_from_round_is_its_rectangle_not_a_disc_of_its_long_side() -> None:
    # Varied soak seed 5167: a cup seen merged with what stood behind it measured 218 x 79 mm; as a disc
    # 218 mm across it walled off a block 7 cm away, which was refused as hemmed in.
    from plantorv.geometry.grasping import ObjectPose, find_grasp, pose_footprint
    from plantorv.knowledge.spots import object_outline

    long_cup = ObjectPose("cup", "cylinder", (0.20, -0.10, 0.086), 0.0, 0.079, 0.218, 0.086)
    block = ObjectPose("b", "block", (0.20, -0.02, 0.04), 0.0, 0.04, 0.04, 0.04)
    assert not pose_footprint(long_cup).circle and pose_footprint(long_cup).hy == pytest.approx(0.0395)
    grasp, _ = find_grasp(block, [long_cup, block], 0.025)
    assert grasp is not None
    round_cup = ObjectPose("cup", "cylinder", (0.20, -0.10, 0.086), 0.0, 0.078, 0.080, 0.086)
    assert pose_footprint(round_cup).circle
    assert not object_outline((0.2, -0.1), (0.22, 0.08), (0.218, 0.079), 0.0, True).circle
    assert object_outline((0.2, -0.1), (0.08, 0.08), (0.080, 0.078), 0.0, True).circle
