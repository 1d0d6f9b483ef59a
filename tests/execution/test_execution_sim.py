"""The simulated UR3 + 2F-85 on the synthetic world: plans really move objects; grasps can miss."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.errors import SafetyError
from plantorv.execution import kinematics
from plantorv.execution.poses import TcpPose
from plantorv.execution.runner import execute_plan
from plantorv.execution.sim_robot import SimRobot
from plantorv.model.plan import MotionStep, Plan, PlanAction
from plantorv.model.symbolic import Atom
from plantorv.sim.scenes import load_world
from tests.execution.execfixtures import block, move_to_tray, scene_from_world, sort_plan, sort_world


def test_forward_and_inverse_kinematics_agree() -> None:
    tool = np.eye(4)
    tool[2, 3] = 0.174
    target = TcpPose.top_down(0.3, -0.1, 0.05, 0.4).transform().matrix()
    q = kinematics.inverse(target, kinematics.UR3_HOME_Q, tool)
    assert q is not None
    assert kinematics.forward(q, tool) == pytest.approx(target, abs=1e-4)
    assert kinematics.inverse(TcpPose.top_down(0.7, 0.0, 0.05).transform().matrix(), kinematics.UR3_HOME_Q, tool) is None


def test_sort_plan_moves_the_blocks_into_their_trays() -> None:
    w = sort_world()
    report = execute_plan(sort_plan(w), scene_from_world(w), SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    assert w.get("b_red").support == "t_red" and w.get("b_blue").support == "t_blue"
    assert w.problems() == []
    assert report.goal_reached and Atom(predicate="in", args=("b_red", "t_red")) in report.final_atoms
    assert report.duration_s > 5 and report.ticks > 100  # simulated seconds, not wall time


def test_paper_sort_trays_demo_reaches_the_goal() -> None:
    from plantorv.sim.scene import scene_from_world as gt_scene

    w = load_world("sim:demo:sort-trays")
    scene = gt_scene(w, "sim:demo:sort-trays")
    tape = move_to_tray(0, "measuring_tape", "red_tray", 0.0)
    box = PlanAction(index=1, name="move_tray_to_tray", parameters=("orange_small_box", "blue_tray", "red_tray"), start=5.0, duration=5.0,
                     steps=(MotionStep(kind="pick", object="orange_small_box"),
                            MotionStep(kind="place", object="orange_small_box", target="red_tray", target_kind="tray")),
                     at_start=(Atom(predicate="in", args=("orange_small_box", "blue_tray")),),
                     start_del=(Atom(predicate="in", args=("orange_small_box", "blue_tray")),),
                     end_add=(Atom(predicate="in", args=("orange_small_box", "red_tray")),))
    state = sort_plan(sort_world()).state.model_copy(update={"atoms": (
        Atom(predicate="on_table", args=("measuring_tape",)), Atom(predicate="clear", args=("measuring_tape",)),
        Atom(predicate="in", args=("orange_small_box", "blue_tray")))})
    plan = Plan(domain="tray-sorting", actions=(tape, box), state=state)
    robot = SimRobot(w)
    report = execute_plan(plan, scene, robot, speed=0.25)
    assert report.success, report.summary()
    assert w.get("measuring_tape").support == "red_tray"
    assert w.get("orange_small_box").support == "red_tray"  # beside the tape, not on it
    assert w.problems() == []


def test_planner_to_sim_end_to_end() -> None:
    try:
        from plantorv.knowledge.facts import build_state
        from plantorv.knowledge.goals import parse_instruction
        from plantorv.planning.solve import plan_goal
        from plantorv.sim.scene import scene_from_world as gt_scene
    except ImportError as exc:  # another layer not installed in this checkout
        pytest.skip(str(exc))
    w = load_world("sim:demo:tower")
    scene = gt_scene(w, "sim:demo:tower")
    state = build_state(scene)
    plan = plan_goal(state, parse_instruction("stack the red block on the yellow block", state), timeout_s=60)
    report = execute_plan(plan, scene, SimRobot(w), speed=0.25)
    assert report.success, report.summary()
    assert w.get("red_block").support == "yellow_block"


def test_grasp_misses_when_the_object_moved_after_the_photo() -> None:
    w = sort_world()
    scene = scene_from_world(w)
    w.move("b_red", 0.22, -0.12)  # someone moved it: the gripper closes on air
    robot = SimRobot(w)
    report = execute_plan(sort_plan(w), scene, robot, speed=0.25)
    assert not report.success
    assert report.failed_action is not None and report.failed_action.index == 0
    assert "grasp missed" in (report.reason or "")
    assert robot.holding is None and w.get("b_red").support == "table"
    assert robot.commands[-1] == "stop"
    assert not any(c.startswith("moveL") for c in robot.commands[robot.commands.index("stop"):])


def test_unreachable_pose_is_refused_by_inverse_kinematics() -> None:
    robot = SimRobot()
    robot.setup()
    with pytest.raises(SafetyError, match="no inverse-kinematics solution"):
        robot.move_l(TcpPose.top_down(0.49, 0.0, 0.30), 0.1, 0.5)  # inside the box, beyond the arm
    assert robot.motion_done()


def test_joint_space_motion_advances_with_the_simulated_clock() -> None:
    robot = SimRobot()
    robot.setup()
    target = TcpPose.top_down(0.30, 0.10, 0.10, 0.2)
    robot.move_l(target, 0.1, 0.5)
    assert not robot.motion_done()
    for _ in range(1000):
        robot.advance(0.02)
        if robot.motion_done():
            break
    assert robot.motion_done()
    assert robot.tcp_pose().position_m == pytest.approx(target.position_m, abs=1e-4)
    assert robot.clock() > 1.0


def test_two_arms_run_in_parallel_with_a_cross_arm_wait() -> None:
    from plantorv.execution.arms import sim_robots
    from plantorv.model.plan import Ordering
    from plantorv.model.symbolic import Arm
    from plantorv.sim.world import World
    from tests.execution.execfixtures import block, symbolic, tray

    w = World(name="two-arms")
    for o in (block("b_red", "red", 0.20, 0.10), tray("t_red", "red", 0.25, -0.15),
              block("b_blue", "blue", 0.42, 0.12), tray("t_blue", "blue", 0.40, -0.16),
              block("b_green", "green", 0.22, 0.25)):
        w.add(o)
    state = symbolic(w).model_copy(update={"arms": (Arm(symbol="arm1"), Arm(symbol="arm2", base_position_m=(0.6, 0.0, 0.0)))})
    plan = Plan(domain="tray-sorting", state=state, actions=(
        move_to_tray(0, "b_red", "t_red", 0.0, arm="arm1"),
        move_to_tray(1, "b_blue", "t_blue", 0.0, arm="arm2"),
        move_to_tray(2, "b_green", "t_red", 5.0, arm="arm1"),
    ), orderings=(Ordering(before=0, after=1, reason="resource", detail="shared workspace"),))
    robots = sim_robots(plan, w)
    assert robots["arm2"].T_world_base is not None
    report = execute_plan(plan, scene_from_world(w), robots, speed=0.25)
    assert report.success, report.summary()
    assert {o: w.get(o).support for o in ("b_red", "b_blue", "b_green")} == {"b_red": "t_red", "b_blue": "t_blue", "b_green": "t_red"}
    a0, a1, a2 = report.actions
    assert a1.started_s is not None and a0.finished_s is not None and a1.started_s >= a0.finished_s  # the wait held
    assert a2.started_s is not None and a1.finished_s is not None and a2.started_s < a1.finished_s  # arm1 went on in parallel
    assert w.problems() == []


def test_a_two_arm_plan_needs_a_robot_per_arm() -> None:
    from plantorv.errors import ExecutionError
    from plantorv.model.symbolic import Arm

    w = sort_world()
    plan = sort_plan(w)
    two = plan.model_copy(update={
        "actions": (plan.actions[0], plan.actions[1].model_copy(update={"arm": "arm2"})),
        "state": plan.state.model_copy(update={"arms": (Arm(symbol="arm1"), Arm(symbol="arm2", base_position_m=(0.6, 0, 0)))}),
    })
    with pytest.raises(ExecutionError, match="no robot is given for arm2"):
        execute_plan(two, scene_from_world(w), SimRobot(w))


def test_fingers_landing_on_an_object_cause_a_protective_stop() -> None:
    from plantorv.sim.objects import PALETTE, SimObject
    from plantorv.sim.world import World

    w = World(name="bar")
    w.add(SimObject(id="bar", name="red bar", kind="box", color="red", rgb=PALETTE["red"], size_m=(0.12, 0.03, 0.03), x=0.3, y=0.0))
    w.add(SimObject(id="t_red", name="red tray", kind="tray", color="red", rgb=PALETTE["red"], size_m=(0.16, 0.12, 0.04), x=0.30, y=0.20))
    scene = scene_from_world(w)
    w.move("bar", 0.3, 0.0, yaw=1.5708)  # turned after the photo: the open fingers now come down on it
    plan = Plan(domain="d", actions=(move_to_tray(0, "bar", "t_red", 0.0),),
                state=sort_plan(sort_world()).state.model_copy(update={"atoms": (Atom(predicate="on_table", args=("bar",)), Atom(predicate="clear", args=("bar",)))}))
    robot = SimRobot(w)
    report = execute_plan(plan, scene, robot, speed=0.25)
    assert not report.success and "protective stop: a finger hit 'bar'" in (report.reason or "")
    assert w.get("bar").support == "table" and robot.commands[-1] == "stop"


def test_an_object_let_go_where_it_cannot_rest_falls_close_by_and_stays_in_sight() -> None:
    # Seed 5052 of the varied soak: the world kept a released block "held", so no later photo saw it.
    w = sort_world()
    scene = scene_from_world(w)
    t = w.get("t_red")
    w.add(block("intruder", "green", t.x + 0.005, t.y + 0.035, size=0.03))  # put there after the photo
    robot = SimRobot(w)
    report = execute_plan(sort_plan(w), scene, robot, speed=0.25)
    assert not report.success and "cannot rest there" in (report.reason or "") and "it fell to" in (report.reason or "")
    assert robot.holding is None and "b_red" in {o.id for o in w.placed}
    w.check()
