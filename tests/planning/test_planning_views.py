"""Partial order, validator equivalence, plan text, timeline and Gantt chart."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import cv2
import pytest

from plantorv.errors import PlanningError
from plantorv.model.plan import PlanAction
from plantorv.model.symbolic import Atom
from plantorv.planning import convert, engines, render
from plantorv.planning.partial_order import derive_orderings
from plantorv.planning.solve import plan_goal, prepare
from tests.planning import scenes


def _act(i: int, start: float, dur: float, arm: str) -> PlanAction:
    return PlanAction(index=i, name="x", parameters=(arm,), start=start, duration=dur, arm=arm)


def _g(cond=(), add=(), dele=()) -> dict[str, tuple[Atom, ...]]:  # type: ignore[no-untyped-def]
    a = lambda s: Atom(predicate=s.split(":")[0], args=tuple(s.split(":")[1:]))  # noqa: E731
    return {"cond": tuple(map(a, cond)), "add": tuple(map(a, add)), "del": tuple(map(a, dele))}


def test_planning_partial_order_causal_resource_and_reduction() -> None:
    # sorted by start, as plans are
    acts = [_act(0, 0, 2, "arm1"), _act(1, 0, 3, "arm2"), _act(2, 2, 2, "arm1"), _act(3, 4, 2, "arm1"),
            _act(4, 4.5, 2, "arm2")]
    full = [
        _g(add=("holding:arm1:a",)),
        _g(add=("clear:c",)),
        _g(cond=("holding:arm1:a",), add=("on:a:b",)),
        _g(cond=("free:arm1",)),
        _g(cond=("clear:c", "on:a:b")),  # needs arm1's stack: a causal link across arms
    ]
    ords = {(o.before, o.after): o.reason for o in derive_orderings(acts, full)}
    assert ords == {(0, 2): "causal", (2, 3): "resource", (1, 4): "causal", (2, 4): "causal"}
    # (0, 3) is implied by 0 → 2 → 3; 0/1 and 3/4 overlapped in time and stay unordered


def test_planning_partial_order_threat() -> None:
    acts = [_act(0, 0, 2, "arm1"), _act(1, 3, 2, "arm2")]
    full = [_g(cond=("clear:b",)), _g(dele=("clear:b",))]
    (o,) = derive_orderings(acts, full)
    assert (o.before, o.after, o.reason) == (0, 1, "threat")


def test_planning_fast_validator_agrees_with_stock_validator() -> None:
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.engines.plan_validator import TimeTriggeredPlanValidator
    from unified_planning.plans import TimeTriggeredPlan

    st, g = scenes.colors()
    _, _, problem = prepare(st, g)
    winner, _ = engines.race(problem, ["tamer"], 20, lambda o: True)
    good = convert.to_up_plan(problem, winner.actions)
    ta = list(good.timed_actions)
    plans = {
        "good": good,
        "squashed": TimeTriggeredPlan([(Fraction(0), a, d) for _, a, d in ta]),
        "truncated": TimeTriggeredPlan(ta[:-1]),
        "swapped": TimeTriggeredPlan([(ta[1][0], ta[0][1], ta[0][2]), (ta[0][0], ta[1][1], ta[1][2]), *ta[2:]]),
        "shifted": TimeTriggeredPlan([(s + Fraction(1, 2) * k, a, d) for k, (s, a, d) in enumerate(ta)]),
    }
    for name, p in plans.items():
        with TimeTriggeredPlanValidator() as v:
            stock = v.validate(problem, p).status == ValidationResultStatus.VALID
        try:
            convert.validate(problem, p, "test")
            ours = True
        except PlanningError as exc:
            assert "invalid" in str(exc)
            ours = False
        assert ours == stock, name
    assert plans["good"] and not _valid(problem, plans["squashed"])


def _valid(problem, p) -> bool:  # type: ignore[no-untyped-def]
    try:
        convert.validate(problem, p, "t")
        return True
    except PlanningError:
        return False


@pytest.fixture(scope="module")
def two_arm_plan():  # type: ignore[no-untyped-def]
    st, g = scenes.sort_trays(4)
    return plan_goal(st, g, planner="lpg", arms=2)


def test_planning_pddl_plan_text_rereads(two_arm_plan, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from unified_planning.io import PDDLReader

    st, g = scenes.sort_trays(4)
    _, dom, problem = prepare(st, g, arms=2)
    from plantorv.planning.solve import write_pddl

    d, p = write_pddl(problem, dom, tmp_path)
    (tmp_path / "plan.pddl").write_text(render.pddl_plan_text(two_arm_plan))
    reader = PDDLReader()
    again = reader.parse_problem(str(d), str(p))
    up_plan = reader.parse_plan(again, str(tmp_path / "plan.pddl"))
    convert.validate(again, up_plan, "re-read")


def test_planning_timeline_and_gantt(two_arm_plan, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    text = render.timeline_text(two_arm_plan)
    assert "arm1" in text and "arm2" in text and "makespan" in text
    assert len(text.strip().splitlines()) == len(two_arm_plan.actions) + 2
    out = render.write_gantt(two_arm_plan, tmp_path / "g.png")
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 100
    # two lanes drawn: both lane rows contain coloured (non-grey) bar pixels
    for lane in range(2):
        row = img[30 + lane * 46 + 23]
        assert ((row.max(axis=1).astype(int) - row.min(axis=1)) > 60).any()


def test_planning_lpg_plan_line_with_trailing_paren_parses(tmp_path: Path) -> None:
    from unified_planning.io import PDDLWriter
    from up_lpg.lpg_planner import LPGEngine

    st, g = scenes.sort_trays(1)
    _, _, problem = prepare(st, g)
    engines.preload(["lpg"])  # installs the fix
    plan_file = tmp_path / "lpg.plan"
    plan_file.write_text("; Time 0.01\n\n0.0002:   (MOVE_TABLE_TO_TRAY ARM1 RED_BLOCK_0 RED_TRAY) [10.4000])\n")
    writer = PDDLWriter(problem)
    writer.get_domain()  # build the name table the parser looks names up in
    writer.get_problem()
    plan = LPGEngine()._plan_from_file(problem, str(plan_file), writer.get_item_named)
    ((start, ai, dur),) = plan.timed_actions
    assert ai.action.name == "move_table_to_tray" and dur == Fraction(104, 10) and start == Fraction(2, 10000)
    convert.validate(problem, plan, "lpg")
