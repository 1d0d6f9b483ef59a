"""Two arms really in parallel (issue #18, :mod:`plantorv.planning.reassign`): an engine's tray-sorting moves
re-assigned to arms and list-scheduled, kept only when valid and shorter."""

from __future__ import annotations

from pathlib import Path

import pytest

from plantorv.planning import reassign as ra
from plantorv.planning.engines import race
from plantorv.planning.solve import plan_goal, prepare, write_pddl
from tests.planning import scenes, val


@pytest.mark.parametrize("planner", ["lpg", "tamer"])
def test_two_arms_sorting_eight_blocks_take_little_more_than_the_busier_trays_time(planner: str) -> None:
    st, g = scenes.sort_trays(8)
    one = plan_goal(st, g, planner=planner, timeout_s=60, arms=1)
    two = plan_goal(st, g, planner=planner, timeout_s=60, arms=2)
    assert two.validated and {a.arm for a in two.actions} == {"arm1", "arm2"}
    # A move locks its tray from pick to place, so the busier tray's moves, one after another, bound the
    # makespan from below; the schedule comes within a few ε of that bound (engines alone: 0.71x, 0.85x).
    by_tray: dict[str, float] = {}
    for a in one.actions:
        by_tray[a.parameters[-1]] = by_tray.get(a.parameters[-1], 0.0) + a.duration
    bound = max(by_tray.values())
    assert two.makespan <= bound + 0.1 * len(two.actions)
    assert two.makespan <= 0.65 * one.makespan


def test_the_reassigned_plan_passes_val(tmp_path: Path) -> None:
    if not val.available():
        pytest.skip("VAL is not at ../shared/tools/val")
    from plantorv.planning import render

    st, g = scenes.sort_trays(8)
    _, dom, problem = prepare(st, g, "auto", 2)
    d, p = write_pddl(problem, dom, tmp_path)
    plan = plan_goal(st, g, planner="lpg", timeout_s=60, arms=2)
    (tmp_path / "plan.pddl").write_text(render.pddl_plan_text(plan))
    r = val.validate(d, p, tmp_path / "plan.pddl", timeout_s=60)
    assert r is not None and r.returncode == 0, r and r.stdout[-400:]


def test_an_arm_takes_only_the_moves_it_reaches() -> None:
    from plantorv.model.symbolic import Arm

    # The second arm stands far out on the blue side: it reaches the blue tray and the blue blocks (on its
    # side of the table), not the red tray.
    st, g = scenes.sort_trays(6, arms=(Arm(), Arm(symbol="arm2", base_position_m=(0.30, -0.62, 0.0), reach_m=0.7)))
    st = st.model_copy(update={"objects": tuple(
        o.model_copy(update={"position_m": (0.24 + 0.02 * i, -0.32, 0.02)}) if o.symbol.startswith("blue_block") else o
        for i, o in enumerate(st.objects))})
    plan = plan_goal(st, g, planner="lpg", timeout_s=60)
    assert {a.arm for a in plan.actions if a.parameters[-1] == "red_tray"} == {"arm1"}
    assert "arm2" in {a.arm for a in plan.actions if a.parameters[-1] == "blue_tray"}


def test_a_schedule_the_validator_rejects_leaves_the_engines_plan(monkeypatch: pytest.MonkeyPatch) -> None:
    from plantorv.errors import PlanningError

    st, g = scenes.sort_trays(6)
    _, _, problem = prepare(st, g, "auto", 2)
    winner, _ = race(problem, ["lpg"], 30.0, lambda o: True)
    out = ra.reassign(problem, winner.actions)
    assert out != winner.actions  # it does re-schedule this plan ...

    def reject(*_a: object, **_k: object) -> None:
        raise PlanningError("rejected")

    monkeypatch.setattr(ra.convert, "validate", reject)
    assert ra.reassign(problem, winner.actions) == winner.actions  # ... but never returns an unchecked one


def test_one_arm_and_split_pick_place_domains_are_left_alone() -> None:
    st, g = scenes.sort_trays(4)
    _, _, problem = prepare(st, g, "auto", 1)
    winner, _ = race(problem, ["lpg"], 30.0, lambda o: True)
    assert ra.reassign(problem, winner.actions) == winner.actions
    _, _, problem2 = prepare(st, g, "tabletop", 2)
    winner2, _ = race(problem2, ["lpg"], 30.0, lambda o: True)
    assert ra.reassign(problem2, winner2.actions) == winner2.actions


def test_with_two_arms_each_works_its_side_of_the_table() -> None:
    """A block beside one arm's base is never the other arm's: reaching in there, its body would meet the
    first arm's wherever that one waits (execution's interlock only orders arms near the border)."""
    from plantorv.model.symbolic import Arm
    from plantorv.planning.task import ZONE_SLACK_M, build_task

    st, g = scenes.sort_trays(2, arms=(Arm(), Arm(symbol="arm2", base_position_m=(0.60, 0.0, 0.0))))
    objs = [o.model_copy(update={"position_m": (0.16, -0.02, 0.02)}) if o.symbol == "red_block_0"
            else o.model_copy(update={"position_m": (0.30, -0.02, 0.02)}) if o.symbol == "blue_block_1" else o
            for o in st.objects]
    task = build_task(st.model_copy(update={"objects": tuple(objs)}), g.atoms)
    assert task.reaches[("arm1", "red_block_0")] and not task.reaches[("arm2", "red_block_0")]  # 0.16 vs 0.44 m
    assert task.reaches[("arm1", "blue_block_1")] and task.reaches[("arm2", "blue_block_1")]  # the middle: either
    assert ZONE_SLACK_M < 0.44 - 0.16
    one = build_task(st.model_copy(update={"objects": tuple(objs), "arms": (Arm(),)}), g.atoms)
    assert one.reaches[("arm1", "red_block_0")]
