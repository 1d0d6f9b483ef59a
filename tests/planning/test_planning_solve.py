"""Solving: the three demo tasks, multi-arm overlap, hard timeouts, failures as one-line errors."""

from __future__ import annotations

import time

import pytest

from plantorv.errors import PlanningError
from plantorv.model.symbolic import Arm, Goal, Region, SymbolicState
from plantorv.planning import engines
from plantorv.planning.durations import MAX_DURATION, MIN_DURATION
from plantorv.planning.solve import plan_goal
from tests.planning import scenes
from tests.planning.scenes import at


def _check(plan, state, goal) -> None:  # type: ignore[no-untyped-def]
    assert plan.validated
    final = scenes.final_state(list(plan.actions), set(state.atoms))
    missing = [a for a in goal.atoms if a not in final]
    assert not missing, missing
    for a in plan.actions:
        assert MIN_DURATION - 1e-9 <= a.duration <= MAX_DURATION + 1e-9
        assert a.steps and a.arm == "arm1" or a.arm is not None


@pytest.mark.parametrize("planner", ["lpg", "tamer", "auto"])
def test_planning_sort_trays(planner: str) -> None:
    st, g = scenes.sort_trays(4)
    plan = plan_goal(st, g, planner=planner, timeout_s=30)
    assert plan.domain == "tray-sorting" and len(plan.actions) >= 4
    _check(plan, st, g)
    a = plan.actions[0]
    assert [s.kind for s in a.steps] == ["pick", "place"] and a.steps[1].target_kind == "tray"
    assert a.at_start and a.end_add and all(x.predicate in ("in", "on_table", "room") for x in a.at_start)
    assert at("room", a.parameters[2]) in a.at_start and set(plan.state.atoms) >= {at("room", "red_tray"), at("room", "blue_tray")}
    # one arm: every action follows the previous one
    assert len(plan.orderings) == len(plan.actions) - 1
    assert plan.symbols["red_tray"] == "id_red_tray"


def test_planning_tower_from_scattered_blocks() -> None:
    st, g = scenes.tower(6)
    plan = plan_goal(st, g, planner="auto", timeout_s=30)
    assert plan.domain == "stacking"
    _check(plan, st, g)
    kinds = {a.name for a in plan.actions}
    assert "stack" in kinds and "unstack" in kinds


def test_planning_colors_mixed_task_moves_the_blocker_first() -> None:
    st, g = scenes.colors()
    plan = plan_goal(st, g, planner="tamer", timeout_s=30)
    assert plan.domain == "tabletop"
    _check(plan, st, g)
    names = [a.label() for a in plan.actions]
    unstack = next(i for i, n in enumerate(names) if n.startswith("unstack(arm1, orange_block"))
    pick_blue = next(i for i, n in enumerate(names) if "blue_block" in n and n.startswith("pick"))
    assert unstack < pick_blue
    assert any(o.before == unstack and o.reason in ("causal", "resource") for o in plan.orderings)


def test_planning_two_arms_act_in_parallel() -> None:
    st, g = scenes.sort_trays(6)
    plan = plan_goal(st, g, planner="lpg", timeout_s=30, arms=2)
    _check(plan, st, g)
    acts = list(plan.actions)
    assert {a.arm for a in acts} == {"arm1", "arm2"}
    overlap = [(a, b) for a in acts for b in acts if a.index < b.index and a.start < b.end - 1e-6 and b.start < a.end - 1e-6]
    assert overlap, "two arms should overlap in time"
    for a, b in overlap:  # never the same arm or the same tray at once
        assert a.arm != b.arm and a.parameters[2] != b.parameters[2]
    ordered = {(o.before, o.after) for o in plan.orderings}
    assert all((a.index, b.index) not in ordered for a, b in overlap)


def test_planning_goal_already_true_is_an_empty_plan() -> None:
    st, _ = scenes.tower(3)
    g = Goal(instruction="", atoms=(st.atoms[0],))
    plan = plan_goal(st, g)
    assert plan.actions == () and plan.validated and plan.engine == "none"


def test_planning_timeout_is_enforced_on_tamer() -> None:
    st, g = scenes.tower(14, scattered_stacks=4)
    t0 = time.perf_counter()
    with pytest.raises(PlanningError, match=r"timed out: tamer found no plan within 1 s"):
        plan_goal(st, g, planner="tamer", timeout_s=1.0)
    assert time.perf_counter() - t0 < 4.0


def test_planning_not_graspable_goal_is_reported() -> None:
    st, g = scenes.sort_trays(2)
    objs = tuple(o.model_copy(update={"graspable": False}) if o.symbol == "red_block_0" else o for o in st.objects)
    with pytest.raises(PlanningError, match="goal unreachable: object red_block_0 .* is not graspable"):
        plan_goal(SymbolicState(objects=objs, atoms=st.atoms), g)


def test_planning_out_of_reach_object_is_reported() -> None:
    st, g = scenes.sort_trays(2)
    objs = tuple(o.model_copy(update={"position_m": (0.9, 0.0, 0.02)}) if o.symbol == "blue_block_1" else o
                 for o in st.objects)
    with pytest.raises(PlanningError, match="no arm reaches object blue_block_1"):
        plan_goal(SymbolicState(objects=objs, atoms=st.atoms), g)


def test_planning_blocker_that_cannot_be_grasped_is_reported() -> None:
    st, g = scenes.colors()
    objs = tuple(o.model_copy(update={"graspable": False}) if o.symbol == "orange_block" else o for o in st.objects)
    with pytest.raises(PlanningError, match="orange_block .* is not graspable"):
        plan_goal(st.model_copy(update={"objects": objs}), g)


def test_planning_unsolvable_found_by_the_engine() -> None:
    # the red block stands in a region no arm reaches (its own spot is reachable): only search can tell
    st, _ = scenes.colors()
    far = Region(symbol="far_region", center_m=(0.95, 0.0, 0.0))
    atoms = tuple(st.atoms) + (scenes.at("at_region", "red_block", "far_region"),)
    st = st.model_copy(update={"regions": (*st.regions, far), "atoms": atoms})
    g = Goal(instruction="", atoms=(scenes.at("in", "red_block", "red_tray"),))
    with pytest.raises(PlanningError, match="goal unreachable: tamer found no plan for in"):
        plan_goal(st, g, planner="tamer", timeout_s=20, domain="tabletop")


@pytest.mark.parametrize(
    ("atoms", "needle"),
    [
        ((("on", "b1", "b2"), ("on", "b2", "b1")), "cycle"),
        ((("in", "b1", "b2"),), "'b2' is not a tray"),
        ((("on", "b1", "nothing"),), "names 'nothing'"),
        ((("on", "b1", "b2"), ("on", "b3", "b2")), "two objects on b2"),
        ((("near", "b1", "b2"),), "uses predicate 'near'"),
    ],
)
def test_planning_bad_goals_are_one_line_errors(atoms, needle: str) -> None:  # type: ignore[no-untyped-def]
    st, _ = scenes.tower(3)
    g = Goal(instruction="", atoms=tuple(scenes.at(p, *a) for p, *a in atoms))
    with pytest.raises(PlanningError, match=needle):
        plan_goal(st, g)


def test_planning_missing_engine_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(engines, "installed", lambda e: e != "aries")
    st, g = scenes.sort_trays(2)
    with pytest.raises(PlanningError, match="pip install up-aries"):
        plan_goal(st, g, planner="aries")


def test_planning_arms_option_mirrors_the_first_arm() -> None:
    from plantorv.planning.solve import arms_for

    st, _ = scenes.sort_trays(2, arms=(Arm(base_position_m=(0.0, 0.0, 0.0)),))
    arms = arms_for(st, 2)
    assert [a.symbol for a in arms] == ["arm1", "arm2"] and arms[1].base_position_m[0] > 0.4
    with pytest.raises(PlanningError, match="--arms must be at least 1"):
        arms_for(st, 0)


def test_planning_registry_lists_planners_and_the_aries_hint() -> None:
    from plantorv import registry

    assert registry.default_name("planner") == "auto"
    specs = {s.name: s for s in registry.specs("planner")}
    assert {"auto", "lpg", "tamer", "aries"} <= set(specs)
    assert registry.availability(specs["lpg"]) is None and registry.availability(specs["tamer"]) is None
    if not engines.installed("aries"):
        assert "pip install up-aries" in (registry.availability(specs["aries"]) or "")
    planner = registry.load("planner", "lpg")(timeout_s=20)
    st, g = scenes.sort_trays(2)
    assert planner.plan(st, g).engine == "lpg"


@pytest.mark.parametrize("planner", ["lpg", "tamer"])
def test_planning_two_arms_end_with_empty_grippers(planner: str) -> None:
    st, g = scenes.colors()
    plan = plan_goal(st, g, planner=planner, arms=2, timeout_s=30)
    _check(plan, st, g)
    for arm in ("arm1", "arm2"):
        mine = [a for a in plan.actions if a.arm == arm]
        if mine:  # every pick is followed by a place of the same object
            assert mine[-1].steps[-1].kind == "place", [a.label() for a in mine]
            picks = [s.object for a in mine for s in a.steps if s.kind == "pick"]
            places = [s.object for a in mine for s in a.steps if s.kind == "place"]
            assert sorted(picks) == sorted(places)


def test_planning_lpg_quality_mode_gives_a_shorter_tower() -> None:
    st, g = scenes.tower(9)
    fast = plan_goal(st, g, planner="lpg", timeout_s=30)
    good = plan_goal(st, g, planner="lpg-quality", timeout_s=30)
    _check(good, st, g)
    assert good.engine == "lpg-quality" and len(good.actions) <= len(fast.actions)
