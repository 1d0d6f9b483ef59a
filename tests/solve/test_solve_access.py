"""Access (issue #14): an object whose every grasp a neighbour blocks is reached by moving that neighbour
aside first, or both neighbours when it stands between two — planned, valid, executed and verified in the
simulator; when what hems it cannot move, the goal is refused before any motion, and a collective sentence
leaves the object out."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from plantorv.sim.scenes import TRAY_SIZE, make_object
from plantorv.sim.world import World
from tests.conftest import CliResult, assert_error_line

BLOCK = (0.06, 0.035, 0.04)  # elongated: the 2F-85 closes across its short side only
NEIGHBOUR = (0.06, 0.045, 0.04)
BIG_BOX = (0.12, 0.10, 0.05)  # wider than the 2F-85's stroke every way: it stays where it is
GAP_M = 0.012  # the open fingers need ~3 cm beside a face


def _world(path: Path, other_side: str = "") -> Path:
    """The orange block with a white block beside it, and on its other side nothing, a green block
    (``"block"``) or a box the gripper cannot hold (``"box"``)."""
    extra = {"block": ["Green block"], "box": ["Grey box"]}.get(other_side, [])
    w = World(name="hemmed", labels=["Orange tray", "Orange block", "White block", *extra])
    w.add(make_object(w, "Orange tray", "tray", "orange", TRAY_SIZE), 0.33, 0.20, 0.0)
    w.add(make_object(w, "Orange block", "block", "orange", BLOCK), 0.22, -0.02, 0.0)
    off = BLOCK[1] / 2 + GAP_M + NEIGHBOUR[1] / 2
    w.add(make_object(w, "White block", "block", "white", NEIGHBOUR), 0.22, -0.02 + off, 0.0)
    if other_side == "block":
        w.add(make_object(w, "Green block", "block", "green", NEIGHBOUR), 0.22, -0.02 - off, 0.0)
    elif other_side == "box":
        w.add(make_object(w, "Grey box", "box", "grey", BIG_BOX), 0.22, -0.02 - BLOCK[1] / 2 - GAP_M - BIG_BOX[1] / 2, 0.0)
    w.save(path)
    return path


@pytest.fixture(scope="module")
def freed_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path]:
    from plantorv.cli.app import run

    root = tmp_path_factory.mktemp("access")
    world = _world(root / "world.json")
    out = root / "run"
    code = run(["solve", "put the orange block in the orange tray", "--demo", f"sim:file:{world}", "--out", str(out)])
    return code, out


def test_the_neighbour_steps_aside_first_and_the_task_verifies(freed_run: tuple[int, Path]) -> None:
    code, out = freed_run
    data = json.loads((out / "run.json").read_text())
    assert code == 0 and data["outcome"] == "verified", data.get("reason")
    plan = json.loads((out / "attempt_1" / "plan.json").read_text())
    steps = [(a["name"], a["parameters"][1]) for a in plan["actions"]]
    assert plan["validated"] and plan["domain"] == "tabletop"
    assert steps.index(("pick_from_table_freeing", "white_block")) < steps.index(("put_down", "white_block")) \
        < steps.index(("pick_from_table", "orange_block"))
    problem = (out / "attempt_1" / "problem.pddl").read_text()
    assert "(frees white_block orange_block)" in problem and "(grip_free orange_block)" not in problem


def test_the_neighbour_is_not_put_back_where_it_hemmed_the_object(freed_run: tuple[int, Path]) -> None:
    _code, out = freed_run
    after = World.load(out / "world_after.json")
    white, orange = after.get("white_block"), after.get("orange_block")
    assert orange.support == "orange_tray" and white.support == "table"
    assert abs(white.y - (-0.02 + BLOCK[1] / 2 + GAP_M + NEIGHBOUR[1] / 2)) > 0.005 or abs(white.x - 0.22) > 0.005


def test_between_two_neighbours_both_step_aside_and_the_task_verifies(tmp_path: Path) -> None:
    from plantorv.cli.app import run

    world = _world(tmp_path / "world.json", other_side="block")
    out = tmp_path / "run"
    code = run(["solve", "put the orange block in the orange tray", "--demo", f"sim:file:{world}", "--out", str(out)])
    data = json.loads((out / "run.json").read_text())
    assert code == 0 and data["outcome"] == "verified", data.get("reason")
    plan = json.loads((out / "attempt_1" / "plan.json").read_text())
    names = [a["name"] for a in plan["actions"]]
    assert plan["validated"] and names.count("put_down") == 2
    opening, freeing = names.index("pick_from_table_opening"), names.index("pick_from_table_freeing")
    assert opening < freeing < names.index("pick_from_table")
    problem = (out / "attempt_1" / "problem.pddl").read_text()
    assert "(opens white_block green_block orange_block)" in problem
    assert "(opens green_block white_block orange_block)" in problem
    after = World.load(out / "world_after.json")
    assert after.get("orange_block").support == "orange_tray"
    assert {after.get("white_block").support, after.get("green_block").support} == {"table"}


def test_the_two_move_picks_stay_out_of_problems_that_need_none(freed_run: tuple[int, Path]) -> None:
    _code, out = freed_run
    from plantorv.planning.domains import domain_text

    assert "pick_from_table_opening" in domain_text("tabletop")
    problem = (out / "attempt_1" / "problem.pddl").read_text()
    assert "(opens " not in problem


def test_hemmed_by_what_cannot_move_is_refused_before_any_motion(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    world = _world(tmp_path / "world.json", other_side="box")
    r = cli("solve", "put the orange block in the orange tray", "--demo", f"sim:file:{world}", "--out", tmp_path / "run")
    assert_error_line(r, "no grasp of orange_block", "moving no one or two neighbours frees it")
    log = tmp_path / "run" / "execution.log"
    assert not log.exists()


def test_a_collective_sentence_leaves_a_hemmed_object_out(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    from plantorv.cli.access import knowledge_of
    from plantorv.knowledge.goals import parse_instruction
    from plantorv.sim.scene import load_scene_or_sim

    world = _world(tmp_path / "world.json", other_side="box")
    state = knowledge_of(load_scene_or_sim(f"sim:file:{world}")).state
    assert "hemmed(orange_block)" in {str(a) for a in state.derived}
    assert not any(a.predicate in ("frees", "opens") and a.args[-1] == "orange_block" for a in state.derived)
    with pytest.raises(Exception, match="hemmed in"):
        parse_instruction("put the blocks in the matching trays", state)
