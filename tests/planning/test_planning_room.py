"""Tray room in planning: a full tray must be emptied before anything enters it; unmeasured trays are unlimited."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from plantorv.errors import PlanningError
from plantorv.knowledge.facts import build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.model.plan import Plan
from plantorv.model.scene import Scene
from plantorv.model.symbolic import Atom, SymbolicState
from plantorv.planning.solve import plan_goal, prepare, write_pddl
from tests.conftest import assert_one_line_error
from tests.knowledge.knowledge_catalogue import full_trays_scene
from tests.planning import scenes

INTO_RED = ("move_table_to_tray", "move_tray_to_tray", "put_in_tray")


def _trays_state(scene: Scene | None = None) -> SymbolicState:
    return build_state(scene or full_trays_scene())


def _into(plan: Plan, tray: str) -> list[float]:
    """Start times of the actions that put something into ``tray``."""
    return [a.start for a in plan.actions for s in a.steps if s.kind == "place" and s.target == tray]


def _out_of(plan: Plan, obj: str, tray: str) -> list[float]:
    """End times of the actions that take ``obj`` out of ``tray``."""
    return [a.end for a in plan.actions if a.parameters[1] == obj and Atom(predicate="in", args=(obj, tray)) in a.at_start]


def _check_executable(plan: Plan) -> None:
    """Each action's at-start conditions hold when it starts (as execution checks them on the blackboard)."""
    atoms = set(plan.state.atoms)
    events = sorted([(a.start, 1, a) for a in plan.actions] + [(a.end, 0, a) for a in plan.actions],
                    key=lambda e: (e[0], e[1], e[2].index))
    for _, kind, a in events:
        if kind == 1:
            missing = [c for c in a.at_start if c not in atoms]
            assert not missing, (a.label(), missing)
            atoms -= set(a.start_del)
            atoms |= set(a.start_add)
        else:
            atoms -= set(a.end_del)
            atoms |= set(a.end_add)


@pytest.mark.parametrize("planner", ["lpg", "tamer"])
def test_trays_demo_empties_the_red_tray_before_the_red_block_enters(planner: str) -> None:
    state = _trays_state()
    assert Atom(predicate="room", args=("red_tray",)) not in state.atoms
    goal = parse_instruction("put blocks in matching trays", state)
    plan = plan_goal(state, goal, planner=planner, timeout_s=30)
    leaving = _out_of(plan, "blue_block_2", "red_tray")
    entering = _into(plan, "red_tray")
    assert leaving and entering and max(leaving) <= min(entering) + 1e-9, [a.label() for a in plan.actions]
    red = next(a for a in plan.actions if a.parameters[1] == "red_block")
    assert Atom(predicate="room", args=("red_tray",)) in red.at_start
    out = next(a for a in plan.actions if a.parameters[1] == "blue_block_2")
    assert Atom(predicate="room", args=("red_tray",)) in out.end_add
    _check_executable(plan)


@pytest.mark.parametrize("planner", ["lpg", "tamer"])
def test_occupant_not_in_the_goal_is_taken_out_to_make_room(planner: str) -> None:
    state = _trays_state()
    goal = parse_instruction("put the red block in the red tray", state)
    plan = plan_goal(state, goal, planner=planner, timeout_s=30)
    assert plan.domain == "tabletop" and len(plan.actions) == 4  # blue_block_2 may have to go on the table
    assert max(_out_of(plan, "blue_block_2", "red_tray")) <= min(_into(plan, "red_tray")) + 1e-9
    _check_executable(plan)


def _with_blocker_ungraspable(scene: Scene) -> Scene:
    objs = tuple(o.model_copy(update={"depth_spread_mm": 40.0}) if o.id == "blue_block_2" else o for o in scene.objects)
    return scene.model_copy(update={"objects": objs})


def test_full_tray_nothing_can_leave_is_unsolvable_naming_the_tray() -> None:
    state = _trays_state(_with_blocker_ungraspable(full_trays_scene()))
    assert not state.object("blue_block_2").graspable
    goal = parse_instruction("put the red block in the red tray", state)
    with pytest.raises(PlanningError) as err:
        prepare(state, goal)
    msg = str(err.value)
    assert "\n" not in msg and "tray red_tray has no free spot for red_block" in msg and "blue_block_2" in msg


def test_full_tray_cli_error_is_one_line_and_writes_nothing(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from plantorv.io.scenefile import save_scene

    scene = tmp_path / "scene.json"
    save_scene(_with_blocker_ungraspable(full_trays_scene()), scene)
    out = tmp_path / "plan.json"
    r = cli("plan", scene, "put the red block in the red tray", "-o", out)
    # the capacity check, before planning, names the tray, what stays in it and what would not fit
    assert_one_line_error(r, "Red tray holds 0 of these 1 objects", "stays in it (blue_block_2)", "red_block would not fit")
    assert not out.exists()


def test_unmeasured_trays_are_unlimited_and_in_the_plan_state() -> None:
    st, g = scenes.sort_trays(4)  # hand-built: no room atoms, no room_known
    task, dom, problem = prepare(st, g)
    rooms = {a for a in task.init if a.predicate == "room"}
    assert rooms == {Atom(predicate="room", args=(t,)) for t in ("red_tray", "blue_tray")}
    plan = plan_goal(st, g, planner="tamer", timeout_s=30)
    assert rooms <= set(plan.state.atoms)
    _check_executable(plan)


def test_written_pddl_states_room_and_resolves(tmp_path: Path) -> None:
    from unified_planning.io import PDDLReader

    from plantorv.planning.engines import race

    state = _trays_state()
    _, dom, problem = prepare(state, parse_instruction("put blocks in matching trays", state))
    d, p = write_pddl(problem, dom, tmp_path)
    text = p.read_text()
    assert "(room blue_tray)" in text and "(room green_tray)" in text and "(room red_tray)" not in text
    assert "(at start (room ?to))" in d.read_text()
    again = PDDLReader().parse_problem(str(d), str(p))
    winner, _ = race(again, ["tamer"], 20.0, lambda o: True)
    assert winner.status == "solved"
    names = [(Fraction(start), name, params) for start, name, params, _ in winner.actions]
    first_red = min(t for t, n, ps in names if ps[-1] == "red_tray" and n == "move_table_to_tray")
    assert any(t < first_red and ps[1] == "blue_block_2" for t, _, ps in names)


def test_added_arms_are_in_the_plan_state() -> None:
    st, g = scenes.sort_trays(4)
    plan = plan_goal(st, g, planner="lpg", timeout_s=30, arms=2)
    assert [a.symbol for a in plan.state.arms] == ["arm1", "arm2"]
    assert {a.arm for a in plan.actions} <= {"arm1", "arm2"}
    arm2 = plan.state.arms[1]
    assert arm2.base_position_m != plan.state.arms[0].base_position_m


def _red_block_plan() -> tuple[Any, list[Any], Any, Any]:
    """The problem, Tamer's plan for "put the red block in the red tray", its pick and its put."""
    from plantorv.planning.engines import race

    state = _trays_state()
    _, _, problem = prepare(state, parse_instruction("put the red block in the red tray", state))
    winner, _ = race(problem, ["tamer"], 20.0, lambda o: True)
    base = list(winner.actions)
    return (problem, base, next(a for a in base if a[1] == "pick_from_table"),
            next(a for a in base if a[1] == "put_in_tray"))


def test_round_trips_are_dropped_only_when_the_plan_stays_valid(monkeypatch: pytest.MonkeyPatch) -> None:
    from plantorv.planning import simplify
    from plantorv.planning.engines import RawAction

    problem, base, pick, put = _red_block_plan()
    end = max(Fraction(s) + Fraction(d) for s, _, _, d in base) + Fraction(1, 100)  # epsilon-separated
    # the red block taken out of the red tray and put straight back, as LPG sometimes does
    trip: list[RawAction] = [(str(end), "pick_from_tray", ("arm1", "red_block", "red_tray"), pick[3]),
            (str(end + Fraction(pick[3]) + Fraction(1, 100)), "put_in_tray", ("arm1", "red_block", "red_tray"), put[3])]
    assert simplify._valid(problem, base + trip)
    assert simplify.round_trips(problem, base + trip) == [(len(base), len(base) + 1)]
    assert simplify.drop_round_trips(problem, base + trip) == base
    assert simplify.round_trips(problem, base) == []
    monkeypatch.setattr(simplify, "_valid", lambda problem, actions: False)
    assert simplify.drop_round_trips(problem, base + trip) == base + trip  # never returns an unchecked plan


def test_detours_are_dropped_only_when_the_plan_stays_valid(monkeypatch: pytest.MonkeyPatch) -> None:
    """Varied soak seed 5083: LPG's tabletop plan took a red block through the pink tray, onto two blocks and
    the yellow tray before the red tray (30 actions for 14 needed); each stop is a motion and a chance to slip."""
    from plantorv.planning import simplify
    from plantorv.planning.engines import RawAction

    problem, base, pick, put = _red_block_plan()
    # the same block first set down on the table elsewhere, then picked up again for the red tray
    eps = Fraction(1, 100)
    t1 = Fraction(pick[0]) + Fraction(pick[3]) + eps
    t2 = t1 + Fraction(pick[3]) + eps
    t3 = t2 + Fraction(pick[3]) + eps
    wander: list[RawAction] = [pick, (str(t1), "put_down", pick[2], pick[3]), (str(t2), "pick_from_table", pick[2], pick[3]),
                               (str(t3), put[1], put[2], put[3])]
    others = [a for a in base if a not in (pick, put)]
    plan = others + wander
    assert simplify._valid(problem, plan)
    assert simplify.detours(problem, plan) == [(len(others), len(others) + 1, len(others) + 2)]
    kept = simplify.drop_detours(problem, plan)
    assert len(kept) == len(plan) - 2 and simplify._valid(problem, kept)
    assert [a[1] for a in kept if a[2][1:2] == ("red_block",)] == ["pick_from_table", "put_in_tray"]
    assert simplify.detours(problem, base) == []
    monkeypatch.setattr(simplify, "_valid", lambda problem, actions: False)
    assert simplify.drop_detours(problem, plan) == plan  # never returns an unchecked plan


@pytest.mark.parametrize("domain", ["tray-sorting", "tabletop"])
def test_a_tray_the_goal_fills_accepts_only_what_the_goal_sends_and_what_it_holds(domain: str) -> None:
    """Varied soak seed 5225: LPG set a red block aside in the green tray (a valid plan), and the second green
    block then had no room there. A tray the goal fills is no parking spot."""
    st, g = scenes.sort_trays(4)
    goal = g.model_copy(update={"atoms": tuple(a for a in g.atoms if a.args[1] == "red_tray")})
    _, _, problem = prepare(st, goal, domain, None)
    accepts = {(str(k.args[0]), str(k.args[1])) for k, v in problem.initial_values.items()
               if k.is_fluent_exp() and k.fluent().name == "accepts" and v.bool_constant_value()}
    reds = {a.args[0] for a in goal.atoms}
    blues = {o.symbol for o in st.objects if o.type == "block"} - reds
    assert {b for t, b in accepts if t == "red_tray"} == reds
    plan = plan_goal(st, goal, planner="lpg", timeout_s=30, domain=domain)
    assert not [a for a in plan.actions for s in a.steps if s.kind == "place" and s.target == "red_tray" and s.object in blues]


def test_what_a_goal_tray_holds_already_may_step_out_and_back() -> None:
    state = _trays_state()
    goal = parse_instruction("put the red block in the red tray", state)
    _, _, problem = prepare(state, goal)
    accepts = {(str(k.args[0]), str(k.args[1])) for k, v in problem.initial_values.items()
               if k.is_fluent_exp() and k.fluent().name == "accepts" and v.bool_constant_value()}
    residents = {a.args[0] for a in state.atoms if a.predicate == "in" and a.args[1] == "red_tray"}
    assert residents and {b for t, b in accepts if t == "red_tray"} == residents | {"red_block"}
