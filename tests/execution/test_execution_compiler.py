"""Compiler: per-arm sequences, parallel branches with waits, timeouts, condition failures, exports."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import py_trees
import pytest

from plantorv.errors import BackendUnavailableError, ExecutionError
from plantorv.execution.compiler import action_budget_s, compile_plan, execution_order
from plantorv.execution.export import bt_xml, dot_text, render_image, text_tree
from plantorv.execution.runner import execute_plan
from plantorv.model.plan import Ordering, Plan, PlanAction
from plantorv.model.symbolic import Arm, Atom
from tests.execution.execfixtures import FakeArm, move_to_tray, scene_from_world, sort_plan, sort_world


def _abstract(index: int, arm: str | None, start: float, pre: tuple[Atom, ...] = (), add: tuple[Atom, ...] = (),
              over_all: tuple[Atom, ...] = (), at_end: tuple[Atom, ...] = (), duration: float = 1.0) -> PlanAction:
    # No motion steps: exercises the tree logic alone.
    return PlanAction(index=index, name=f"act{index}", parameters=(), start=start, duration=duration, arm=arm,
                      at_start=pre, end_add=add, over_all=over_all, at_end=at_end)


def _run(plan: Plan, robots: dict | None = None, max_ticks: int = 500):  # type: ignore[no-untyped-def]
    arms = robots or {a.symbol: FakeArm.make() for a in plan.state.arms}
    return execute_plan(plan, None, arms, max_ticks=max_ticks), arms


A = Atom(predicate="p", args=("a",))
B = Atom(predicate="p", args=("b",))
C = Atom(predicate="p", args=("c",))


def test_one_arm_is_a_memory_sequence_in_plan_order() -> None:
    w = sort_world()
    compiled = compile_plan(sort_plan(w))
    root = compiled.root
    assert isinstance(root, py_trees.composites.Sequence) and root.memory
    arm = root.children[0]
    assert isinstance(arm, py_trees.composites.Sequence) and arm.memory
    assert [c.name.split()[0] for c in arm.children] == ["a0", "a1"]
    # The fixed action pattern under each timeout.
    body = arm.children[0].children[0]
    assert [c.name.split(" ", 1)[1] for c in body.children] == ["at-start", "start effects", "over-all", "at-end", "end effects", "done"]


def test_world_state_flows_through_effects_and_conditions() -> None:
    plan = Plan(domain="d", actions=(_abstract(0, None, 0.0, add=(B,)), _abstract(1, None, 1.0, pre=(B,), add=(C,))),
                state=__import__("plantorv.model.symbolic", fromlist=["SymbolicState"]).SymbolicState(atoms=(A,)))
    report, _ = _run(plan)
    assert report.success, report.summary()
    assert [r.status for r in report.actions] == ["success", "success"]


def test_failed_at_start_condition_names_the_atom_and_stops_later_actions() -> None:
    from plantorv.model.symbolic import SymbolicState

    plan = Plan(domain="d", actions=(_abstract(0, None, 0.0, pre=(C,)), _abstract(1, None, 1.0)), state=SymbolicState(atoms=(A,)))
    report, arms = _run(plan)
    assert not report.success
    assert report.failed_action is not None and report.failed_action.index == 0
    assert "at-start condition p(c) does not hold" in (report.reason or "")
    assert report.actions[1].status == "pending"


def test_at_end_condition_failure() -> None:
    from plantorv.model.symbolic import SymbolicState

    plan = Plan(domain="d", actions=(_abstract(0, None, 0.0, at_end=(C,)),), state=SymbolicState(atoms=(A,)))
    report, _ = _run(plan)
    assert not report.success and "at-end condition p(c)" in (report.reason or "")


def test_parallel_arms_with_cross_branch_wait() -> None:
    from plantorv.model.symbolic import SymbolicState

    state = SymbolicState(arms=(Arm(symbol="left"), Arm(symbol="right")), atoms=(A,))
    # right's action 1 needs B, which only left's action 0 produces: the wait must hold it back.
    plan = Plan(domain="d", state=state,
                actions=(_abstract(0, "left", 0.0, add=(B,), duration=3), _abstract(1, "right", 0.0, pre=(B,))),
                orderings=(Ordering(before=0, after=1, reason="causal"),))
    compiled = compile_plan(plan)
    assert isinstance(compiled.root, py_trees.composites.Parallel)
    assert compiled.waits == {1: [0]}
    right = compiled.root.children[1].children[0].children[0]
    assert right.children[0].name == "a1 wait for a0"
    arms = {"left": FakeArm.make(polls=5), "right": FakeArm.make()}
    report, _ = _run(plan, arms)
    assert report.success, report.summary()
    assert report.actions[1].started_s is not None and report.actions[0].finished_s is not None


def test_wait_fails_when_the_awaited_action_fails() -> None:
    from plantorv.model.symbolic import SymbolicState

    state = SymbolicState(arms=(Arm(symbol="left"), Arm(symbol="right")), atoms=(A,))
    plan = Plan(domain="d", state=state, actions=(_abstract(0, "left", 0.0, pre=(C,)), _abstract(1, "right", 0.0)),
                orderings=(Ordering(before=0, after=1, reason="causal"),))
    report, _ = _run(plan)
    assert not report.success and report.failed_action is not None and report.failed_action.index == 0


def test_timeout_halts_a_hung_motion_and_stops_the_robot() -> None:
    w = sort_world()
    plan = sort_plan(w)
    arm = FakeArm.make(hang=True)
    report = execute_plan(plan, scene_from_world(w), arm, max_ticks=100_000)
    assert not report.success
    assert "timed out after 60.0 s" in (report.reason or "")
    assert ("stop", None) in arm.backend_calls
    moves_after_stop = arm.backend_calls[arm.backend_calls.index(("stop", None)):]
    assert all(c[0] != "move_l" for c in moves_after_stop)


def test_over_all_guard_halts_motion_when_condition_is_deleted() -> None:
    from plantorv.model.symbolic import SymbolicState

    w = sort_world()
    base = move_to_tray(0, "b_red", "t_red", 0.0)
    # The action's own start effect deletes what its over-all condition needs: the guard must fire.
    act = base.model_copy(update={"over_all": (Atom(predicate="on_table", args=("b_red",)),)})
    plan = sort_plan(w).model_copy(update={"actions": (act,), "orderings": ()})
    assert isinstance(plan.state, SymbolicState)
    arm = FakeArm.make(polls=3)
    report = execute_plan(plan, scene_from_world(w), arm)
    assert not report.success and "over-all condition on_table(b_red) stopped holding" in (report.reason or "")


def test_budget_is_factor_times_duration_with_a_floor() -> None:
    assert action_budget_s(_abstract(0, None, 0, duration=5)) == 60.0
    assert action_budget_s(_abstract(0, None, 0, duration=100)) == 400.0


def test_orderings_reorder_and_cycles_are_refused() -> None:
    acts = (_abstract(0, None, 0.0), _abstract(1, None, 0.0), _abstract(2, None, 0.0))
    plan = Plan(domain="d", actions=acts, orderings=(Ordering(before=2, after=0, reason="causal"),))
    assert [a.index for a in execution_order(plan)] == [1, 2, 0]
    cyc = plan.model_copy(update={"orderings": (Ordering(before=0, after=1, reason="causal"), Ordering(before=1, after=0, reason="threat"))})
    with pytest.raises(ExecutionError, match="cycle"):
        compile_plan(cyc)
    bad = plan.model_copy(update={"orderings": (Ordering(before=0, after=9, reason="causal"),)})
    with pytest.raises(ExecutionError, match="action 9"):
        compile_plan(bad)


def test_exports_text_dot_and_groot_xml() -> None:
    compiled = compile_plan(sort_plan(sort_world()))
    uni = text_tree(compiled.root)
    assert "a0 move_to_tray(b_red, t_red) @arm1" in uni and "a1 motion" in uni
    asc = text_tree(compiled.root, ascii_only=True)
    assert asc.isascii()
    assert not uni.isascii() and uni != asc  # whatever encoding stdout had when py_trees was imported
    dot = dot_text(compiled.root)
    assert dot.startswith(("digraph", "strict digraph")) and "pastafarianism" not in dot
    assert "plan_tray_sorting" in dot.split("{")[0], dot.split("{")[0]
    root = ET.fromstring(bt_xml(compiled.root))
    assert root.get("BTCPP_format") == "4" and root.get("main_tree_to_execute") == "Plan"
    tree = root.find("BehaviorTree")
    assert tree is not None
    timeouts = tree.findall(".//Timeout")
    assert [t.get("msec") for t in timeouts] == ["60000", "60000"]
    motion = tree.find(".//RunMotion")
    assert motion is not None and motion.get("steps") == "pick b_red; place b_red tray t_red"
    guard = tree.find(".//ReactiveSequence")
    assert guard is not None and guard[0].tag == "OverAll"
    model = root.find("TreeNodesModel")
    assert model is not None
    ports = {el.get("ID"): {p.get("name") for p in el} for el in model}
    builtin = {"Timeout": {"msec"}, "SequenceWithMemory": set(), "Sequence": set(), "Parallel": {"success_count", "failure_count"},
               "ReactiveSequence": set()}
    for el in tree.iter():
        if el.tag == "BehaviorTree":
            continue
        allowed = builtin.get(el.tag, ports.get(el.tag))
        assert allowed is not None, f"undeclared node {el.tag}"
        assert set(el.attrib) - {"name"} <= allowed, (el.tag, el.attrib)  # BehaviorTree.CPP rejects undeclared ports


def test_live_status_changes_between_ticks() -> None:
    compiled = compile_plan(sort_plan(sort_world()))
    before = text_tree(compiled.root)
    compiled.root.tick_once()
    after = text_tree(compiled.root)
    assert before != after and "✕" in after  # no robot attached: the motion fails, shown with its status


def test_png_without_graphviz_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    monkeypatch.setattr(shutil, "which", lambda name: None)
    compiled = compile_plan(sort_plan(sort_world()))
    with pytest.raises(BackendUnavailableError, match="graphviz"):
        render_image(compiled.root, "png")


def test_over_all_violated_by_the_other_arm_halts_the_motion_mid_move() -> None:
    from plantorv.model.plan import MotionStep
    from plantorv.model.symbolic import SymbolicState

    w = sort_world()
    state = sort_plan(w).state
    x = Atom(predicate="free", args=("zone",))
    state = state.model_copy(update={"arms": (Arm(symbol="left"), Arm(symbol="right", base_position_m=(0.6, 0, 0))), "atoms": (*state.atoms, x)})
    assert isinstance(state, SymbolicState)
    slow = move_to_tray(0, "b_red", "t_red", 0.0, arm="left").model_copy(update={"over_all": (x,)})
    # The right arm's action deletes the zone atom only after waiting some ticks for a move of its own.
    grab = PlanAction(index=1, name="claim", parameters=(), start=0.0, duration=1.0, arm="right",
                      steps=(MotionStep(kind="pick", object="b_blue"),), start_add=(), end_del=(x,))
    plan = Plan(domain="d", state=state, actions=(slow, grab))
    left, right = FakeArm.make(polls=40), FakeArm.make(polls=2)
    report = execute_plan(plan, scene_from_world(w), {"left": left, "right": right})
    assert not report.success
    assert report.failed_action is not None and report.failed_action.index == 0
    assert "over-all condition free(zone) stopped holding" in (report.reason or "")
    moves = [c for c in left.backend_calls if c[0] == "move_l"]
    assert moves and ("stop", None) in left.backend_calls  # it was moving, and was stopped
    assert left.backend_calls[-1][0] in ("stop", "close")
