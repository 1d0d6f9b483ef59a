"""What a stopped tree leaves in the gripper is set down on the table (execution.recovery), where the
next photo sees it; nothing held, nothing moves."""

from __future__ import annotations

from plantorv.execution.runner import execute_plan
from plantorv.execution.sim_robot import SimRobot
from plantorv.model.plan import MotionStep, Plan, PlanAction
from tests.execution.execfixtures import full_tray_world, scene_from_world, symbolic


def _pick_then_place(obj: str, tray: str) -> tuple[PlanAction, PlanAction]:
    # As the stacking and tabletop domains plan it: the pick and the place are two actions.
    pick = PlanAction(index=0, name="pick_from_table", parameters=("arm1", obj), start=0.0, duration=5.0,
                      steps=(MotionStep(kind="pick", object=obj),))
    place = PlanAction(index=1, name="put_in_tray", parameters=("arm1", obj, tray), start=5.1, duration=5.0,
                       steps=(MotionStep(kind="place", object=obj, target=tray, target_kind="tray"),))
    return pick, place


def test_an_object_held_when_its_place_is_refused_goes_down_on_the_table() -> None:
    w = full_tray_world()
    robot = SimRobot(w)
    plan = Plan(domain="d", state=symbolic(w), actions=_pick_then_place("b", "t"))
    report = execute_plan(plan, scene_from_world(w), robot, speed=0.25)
    assert not report.success and "tray t has no free spot for b" in (report.reason or "")
    assert w.held == [] and w.get("b").support == "table"
    assert len(report.notes) == 1 and "b was still in the gripper: put down on the table" in report.notes[0]
    x, y, bottom, _top, _yaw = report.final_boxes["b"]
    assert abs(w.get("b").x - x) < 0.005 and abs(w.get("b").y - y) < 0.005 and abs(bottom) < 0.005
    assert w.problems() == []


def test_a_refusal_before_anything_is_picked_moves_nothing_more() -> None:
    w = full_tray_world()
    robot = SimRobot(w)
    pick, place = _pick_then_place("b", "t")
    both = PlanAction(index=0, name="move_table_to_tray", parameters=("arm1", "b", "t"), start=0.0, duration=5.0,
                      steps=(*pick.steps, *place.steps))
    report = execute_plan(Plan(domain="d", state=symbolic(w), actions=(both,)), scene_from_world(w), robot, speed=0.25)
    assert not report.success and report.notes == []
    assert not any(c.startswith("moveL") for c in robot.commands)
