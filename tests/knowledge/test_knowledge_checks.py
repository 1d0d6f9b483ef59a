"""Goal checks by clingo (goalcheck.lp) and verification after re-perception."""

from __future__ import annotations

import json

from plantorv.io.scenefile import load_scene, scene_from_dict
from plantorv.knowledge.checks import check_goal, verify
from plantorv.knowledge.facts import build_state
from plantorv.model.symbolic import Atom, Goal
from tests.knowledge.knowledge_catalogue import SCENES


def A(p: str, *args: str) -> Atom:  # noqa: N802
    return Atom(predicate=p, args=args)


STATE = build_state(load_scene(SCENES / "paper_tower.json"))


def kinds(*atoms: Atom) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for i in check_goal(Goal(instruction="t", atoms=atoms), STATE):
        out.setdefault(i.severity, []).append(i.kind)
    return out


def test_consistent_goal_has_no_errors() -> None:
    got = kinds(A("in", "yellow_block", "blue_tray"), A("on", "red_block", "yellow_block"))
    assert "error" not in got


def test_contradictions() -> None:
    assert kinds(A("in", "red_block", "red_tray"), A("in", "red_block", "blue_tray"))["error"] == ["two_places"]
    assert kinds(A("in", "red_block", "red_tray"), A("on_table", "red_block"))["error"] == ["two_places"]
    assert kinds(A("on", "red_block", "yellow_block"), A("on", "orange_block", "yellow_block"))["error"] == ["two_on_one"]
    cyc = kinds(A("on", "red_block", "yellow_block"), A("on", "yellow_block", "orange_block"), A("on", "orange_block", "red_block"))
    assert set(cyc["error"]) == {"stack_cycle"}
    assert kinds(A("on", "red_block", "red_block"))["error"] == ["on_itself"]
    assert kinds(A("in", "red_block", "yellow_block"))["error"] == ["not_a_tray"]
    assert kinds(A("on", "red_block", "blue_tray"))["error"] == ["onto_tray"]
    assert kinds(A("in", "red_tray", "blue_tray"))["error"] == ["moves_fixed"]
    assert kinds(A("clear", "yellow_block"), A("on", "red_block", "yellow_block"))["error"] == ["covered_but_clear"]
    assert kinds(A("in", "ghost", "red_tray"))["error"] == ["unknown_symbol"]
    assert kinds(A("at_region", "red_block", "between_x_y"))["error"] == ["unknown_region"]
    assert kinds(A("under", "red_block", "red_tray"))["error"] == ["syntax"]
    assert kinds(A("in", "red_block"))["error"] == ["syntax"]


def test_satisfied_and_ungraspable_are_not_errors() -> None:
    got = kinds(A("in", "yellow_block", "red_tray"), A("at_region", "red_block", "between_blue_tray_red_tray"))
    assert got == {"info": ["satisfied", "satisfied"]}
    data = json.loads((SCENES / "paper_tower.json").read_text())
    data["objects"][4]["size_m"] = [0.09, 0.09, 0.04]  # red block now wider than the 2F-85 opens
    wide = build_state(scene_from_dict(data))
    issues = check_goal(Goal(instruction="t", atoms=(A("in", "red_block", "red_tray"),)), wide)
    assert [(i.severity, i.kind) for i in issues] == [("warning", "ungraspable")]


def test_inconsistent_scene_is_warned_about() -> None:
    s = build_state(load_scene(SCENES / "inconsistent.json"))
    issues = check_goal(Goal(instruction="t", atoms=(A("in", "blue_block", "red_tray"),)), s)
    assert ("warning", "inconsistent") in [(i.severity, i.kind) for i in issues]


def test_verify_after_re_perception() -> None:
    goal = Goal(instruction="t", atoms=(A("in", "yellow_block", "blue_tray"), A("in", "orange_block", "red_tray")))
    assert verify(goal, STATE) == {goal.atoms[0]: False, goal.atoms[1]: True}
    data = json.loads((SCENES / "paper_tower.json").read_text())
    data["objects"][2]["position_base_m"] = [0.30, 0.15, 0.0275]  # the yellow block now sits in the blue tray
    after = build_state(scene_from_dict(data))
    assert all(verify(goal, after).values())
