"""An engine that crashes or errors never ends planning while another engine can still answer.

The soak case (seeds 1017/1019): a measured-full tray holding one block of its own colour, a second block
to go in. The task used to keep no place to park the first block, so the problem had no plan; LPG-td 1.4
segfaults on such a problem ("Computing mutex...") and that error was reported instead of an answer.
"""

from __future__ import annotations

from typing import Any

import pytest
from unified_planning.shortcuts import BoolType, DurativeAction, EndTiming, Fluent, Object, Problem, UserType

from plantorv.errors import PlanningError
from plantorv.model.symbolic import ROOM_KNOWN, Arm, Atom, Goal, SymbolicState
from plantorv.planning import convert, engines
from plantorv.planning.solve import _failure, plan_goal, prepare
from tests.planning import scenes
from tests.planning.test_planning_room import _check_executable

at = scenes.at


def _full_tray() -> tuple[SymbolicState, Goal]:
    """yellow_tray was measured and has no free spot; yellow_block_1 is in it, yellow_block_2 must join."""
    objs = (scenes.tray("yellow_tray", 0.23, -0.30, "yellow"),
            scenes.block("yellow_block_1", 0.23, -0.30, 0.03, color="yellow"),
            scenes.block("yellow_block_2", 0.30, -0.10, color="yellow"))
    atoms = (at("in", "yellow_block_1", "yellow_tray"), at("clear", "yellow_block_1"),
             at("on_table", "yellow_block_2"), at("clear", "yellow_block_2"))
    state = SymbolicState(objects=objs, atoms=atoms, arms=(Arm(),), derived=(at(ROOM_KNOWN, "yellow_tray"),))
    goal = (at("in", "yellow_block_1", "yellow_tray"), at("in", "yellow_block_2", "yellow_tray"))
    return state, Goal(instruction="put blocks in matching trays", atoms=goal)


def test_full_tray_task_keeps_the_table_to_park_the_occupant_and_lpg_solves_it() -> None:
    state, goal = _full_tray()
    task, dom, _ = prepare(state, goal)
    assert task.leavers == ["yellow_block_1"] and dom == "tabletop"
    plan = plan_goal(state, goal, planner="lpg", timeout_s=30)
    assert plan.engine == "lpg" and plan.validated
    out = [a for a in plan.actions if a.name == "pick_from_tray" and a.parameters[1] == "yellow_block_1"]
    into = [a.start for a in plan.actions if a.name == "put_in_tray" and a.parameters[1] == "yellow_block_2"]
    assert out and into and min(a.end for a in out) <= min(into) + 1e-9
    _check_executable(plan)


def test_lpg_crash_on_the_unsolvable_tray_sorting_problem_is_an_error_not_an_answer() -> None:
    """Forced into tray-sorting (no put-down) the goal has no plan; LPG segfaults instead of saying so."""
    state, goal = _full_tray()
    _, _, problem = prepare(state, goal, domain="tray-sorting")
    winner, _ = engines.race(problem, ["lpg"], 20.0, lambda o: True)
    assert winner.status == "error" and "the LPG binary failed" in winner.message, winner
    with pytest.raises(PlanningError) as err:
        plan_goal(state, goal, planner="lpg", domain="tray-sorting", timeout_s=20)
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("no planning engine found a plan (lpg failed: ")


def test_portfolio_answers_with_tamer_when_lpg_crashes() -> None:
    state, goal = _full_tray()
    with pytest.raises(PlanningError) as err:
        plan_goal(state, goal, planner="auto", domain="tray-sorting", timeout_s=20)
    msg = str(err.value)
    assert msg.startswith("goal unreachable: tamer found no plan"), msg
    assert "yellow_tray start with no free spot" in msg and "lpg" not in msg


def _empty_init_problem() -> Any:
    """Every fluent starts false, so the written ``(:init)`` is empty: LPG-td rejects that as a syntax error."""
    light = UserType("Light")
    done = Fluent("done", BoolType(), l=light)
    switch = DurativeAction("switch", l=light)
    switch.set_fixed_duration(2)
    switch.add_effect(EndTiming(), done(switch.l), True)
    p = Problem("empty_init")
    p.add_fluent(done, default_initial_value=False)
    p.add_action(switch)
    p.add_object(Object("x", light))
    p.add_goal(done(p.object("x")))
    return p


def test_an_engine_error_starts_the_next_engine_at_once_and_its_plan_is_validated() -> None:
    problem = _empty_init_problem()
    validated: list[str] = []

    def accept(outcome: engines.EngineOutcome) -> bool:  # what plan_goal does with every solved outcome
        convert.validate(problem, convert.to_up_plan(problem, outcome.actions), outcome.engine)
        validated.append(outcome.engine)
        return True

    # Tamer is scheduled after the deadline: it can only answer if LPG's error starts it early
    winner, outcomes = engines.race(problem, ["lpg", "tamer"], 20.0, accept, {"tamer": 30.0})
    assert [o.status for o in outcomes] == ["error", "solved"], outcomes
    assert "initial facts" in outcomes[0].message
    assert winner.engine == "tamer" and validated == ["tamer"]
    assert [a[1:3] for a in winner.actions] == [("switch", ("x",))]


def test_when_every_engine_fails_the_error_names_each_one_on_one_line() -> None:
    goal = Goal(instruction="x", atoms=(Atom(predicate="in", args=("a", "t")),))
    outs = [engines.EngineOutcome("lpg", "error", message="INTERNAL_ERROR the LPG binary failed (killed by SIGSEGV)"),
            engines.EngineOutcome("tamer", "error", message="KeyError: 'region_time'")]
    msg = _failure(outs[-1], outs, [], goal, 60.0)
    assert msg == ("no planning engine found a plan (lpg failed: INTERNAL_ERROR the LPG binary failed (killed by "
                   "SIGSEGV); tamer failed: KeyError: 'region_time')")
    outs[1] = engines.EngineOutcome("tamer", "timeout")
    assert _failure(outs[-1], outs, [], goal, 60.0).endswith("; tamer timed out after 60 s)")
    outs[1] = engines.EngineOutcome("tamer", "unsolvable")
    assert _failure(outs[-1], outs, [], goal, 60.0).startswith("goal unreachable: tamer found no plan for in(a,t)")


def _first_answer(tmp_path: Any, monkeypatch: pytest.MonkeyPatch, actions: list[Any]) -> Any:
    """Engines whose first run answers "solved" with ``actions``; later runs are real. The marker file says
    whether the first run happened (the children are forked: only the file system is shared)."""
    real = engines._solve_in_child
    first = tmp_path / "first"

    def flaky(conn: Any, engine: str, problem: Any) -> None:
        if not first.exists():
            first.write_text("x")
            conn.send(engines.EngineOutcome(engine, "solved", list(actions), 0.01))
            conn.close()
            return
        real(conn, engine, problem)

    monkeypatch.setattr(engines, "_solve_in_child", flaky)
    return first


BAD = [("0", "move_table_to_tray", ("arm1", "red_block_0", "red_tray"), "1")]  # short of the goal


def test_an_empty_plan_from_an_engine_runs_it_once_more(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """An engine that says "solved" with no actions while goals are left (LPG -quality now and then, on a
    loaded machine) is run again instead of the plan being rejected as invalid."""
    st, g = scenes.sort_trays(2)
    first = _first_answer(tmp_path, monkeypatch, [])
    plan = plan_goal(st, g, planner="lpg", timeout_s=30)
    assert first.exists() and plan.engine == "lpg" and len(plan.actions) == 2
    _check_executable(plan)


def test_a_plan_the_validator_rejects_runs_the_engine_once_more(tmp_path: Any, monkeypatch: pytest.MonkeyPatch) -> None:
    """CI on a loaded machine: LPG's -quality mode returned a plan short of the goal (a file read half-written)
    and the run failed with "invalid (unsatisfied_goals)". The engine is run once more; a second bad plan is
    the answer."""
    st, g = scenes.sort_trays(2)
    first = _first_answer(tmp_path, monkeypatch, BAD)
    plan = plan_goal(st, g, planner="lpg", timeout_s=30)
    assert first.exists() and plan.engine == "lpg" and len(plan.actions) == 2

    def always_bad(conn: Any, engine: str, problem: Any) -> None:
        conn.send(engines.EngineOutcome(engine, "solved", list(BAD), 0.01))
        conn.close()

    monkeypatch.setattr(engines, "_solve_in_child", always_bad)
    with pytest.raises(PlanningError, match="invalid"):
        plan_goal(st, g, planner="lpg", timeout_s=30)
