"""Capacity (issue #14): the objects a goal sends into one tray are packed by execution's tray search
before any plan; what does not fit is refused naming the tray and how many it holds."""

from __future__ import annotations

from typing import Any

import pytest

from plantorv.errors import GoalError
from plantorv.io.scenefile import scene_from_dict
from plantorv.knowledge.capacity import check_capacity, make_room
from plantorv.knowledge.facts import build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.model.symbolic import Atom
from tests.knowledge.knowledge_catalogue import block, scene, tray

CUBE = (0.05, 0.05, 0.04)


def _turned_tray(oid: str, color: str, xy: tuple[float, float]) -> dict[str, Any]:
    t = tray(oid, color, xy)
    t["size_m"] = [0.16, 0.12, 0.04]
    t["position_base_m"] = [xy[0], xy[1], 0.02]
    t["footprint_m"], t["footprint_yaw_rad"] = [0.16, 0.12], 0.0
    return t


def _scene_dicts(n_blocks: int, inside: int = 0) -> list[dict[str, Any]]:
    objs = [_turned_tray("t", "red", (0.30, 0.20)), tray("u", "blue", (0.30, -0.22))]
    objs += [block(f"b{i}", "green", (0.15 + 0.07 * (i % 3), -0.02 + 0.08 * (i // 3)), size=CUBE) for i in range(n_blocks)]
    objs += [block(f"i{i}", "white", (0.27 + 0.06 * i, 0.20), bottom=0.005, size=CUBE) for i in range(inside)]
    return objs


def _scene(n_blocks: int, inside: int = 0) -> Any:
    return scene_from_dict(scene(_scene_dicts(n_blocks, inside)))


def test_more_than_the_floor_holds_is_refused_with_the_count() -> None:
    sc = _scene(4)
    state = build_state(sc)
    goal = parse_instruction("put the green blocks in the red tray", state)
    with pytest.raises(GoalError) as info:
        check_capacity(sc, state, goal.atoms)
    msg = str(info.value)
    assert "red tray holds 2 of these 4 objects" in msg and "would not fit" in msg and "\n" not in msg


def test_what_fits_passes() -> None:
    sc = _scene(2)
    state = build_state(sc)
    check_capacity(sc, state, parse_instruction("put the green blocks in the red tray", state).atoms)


def test_what_stays_in_the_tray_takes_its_room() -> None:
    sc = _scene(2, inside=1)
    state = build_state(sc)
    # The goal wants the white block to stay: refused, naming it.
    goal = parse_instruction("put the green blocks and the white block in the red tray", state)
    with pytest.raises(GoalError, match="holds 1 of these 2 objects .* beside what stays in it \\(white_block\\)"):
        check_capacity(sc, state, goal.atoms)
    # Sent elsewhere by the same goal, it leaves room.
    goal2 = parse_instruction("put the green blocks in the red tray and the white block in the blue tray", state)
    assert check_capacity(sc, state, goal2.atoms) == []


def test_an_object_the_goal_never_names_leaves_the_tray_to_make_room() -> None:
    """Seed 5211 of the varied soak: a yellow block (no yellow tray) sat in the blue tray, and the two blue
    blocks did not both fit beside it; the run was refused although taking it out makes room."""
    sc = _scene(2, inside=1)
    state = build_state(sc)
    goal = parse_instruction("put the green blocks in the red tray", state)
    assert check_capacity(sc, state, goal.atoms) == [Atom(predicate="on_table", args=("white_block",))]
    plan_state, roomy = make_room(sc, state, goal)
    assert roomy.atoms[:len(goal.atoms)] == goal.atoms and roomy.atoms[-1] == Atom(predicate="on_table", args=("white_block",))
    assert any("white_block leaves the red_tray to make room" in n for n in roomy.notes)
    # One free spot is not room for both: the plan's state has no room(red_tray), so the white block leaves first.
    room = Atom(predicate="room", args=("red_tray",))
    assert state.holds(room) and not plan_state.holds(room)
    # Only as many as make room: with one block entering, the white block stays where it is.
    one = parse_instruction("put the first green block in the red tray", state)
    assert make_room(sc, state, one) == (state, one)


def test_the_plan_takes_the_set_aside_object_out_before_anything_goes_in() -> None:
    from plantorv.planning.backends import make_planner

    sc = _scene(2, inside=1)
    state = build_state(sc)
    plan_state, goal = make_room(sc, state, parse_instruction("put the green blocks in the red tray", state))
    plan = make_planner("lpg", timeout_s=30).plan(plan_state, goal)
    steps = [(a.name, a.parameters) for a in sorted(plan.actions, key=lambda a: a.start)]
    out = next(i for i, (_, args) in enumerate(steps) if "white_block" in args)
    ins = [i for i, (name, args) in enumerate(steps) if "red_tray" in args and "white_block" not in args]
    assert ins and all(i > out for i in ins), steps


def test_an_object_too_big_to_grasp_stays_and_the_goal_is_refused() -> None:
    objs = [_turned_tray("t", "red", (0.30, 0.20)), tray("u", "blue", (0.30, -0.22))]
    objs += [block(f"b{i}", "green", (0.15 + 0.07 * i, -0.02), size=CUBE) for i in range(2)]
    objs.append(block("i0", "white", (0.30, 0.20), bottom=0.005, size=(0.10, 0.095, 0.03)))  # wider than the open fingers
    sc = scene_from_dict(scene(objs))
    state = build_state(sc)
    assert not state.object("white_block").graspable
    goal = parse_instruction("put the green blocks in the red tray", state)
    with pytest.raises(GoalError, match="beside what stays in it \\(white_block\\)"):
        check_capacity(sc, state, goal.atoms)


def test_the_cli_refuses_an_overfull_tray_in_one_line(tmp_path: Any, cli: Any) -> None:
    import json

    from plantorv.io.scenefile import scene_to_json
    from tests.conftest import assert_error_line

    path = tmp_path / "scene.json"
    path.write_text(scene_to_json(_scene(4)))
    r = cli("pddl", path, "put the green blocks in the red tray", "-o", tmp_path / "pddl")
    assert_error_line(r, "red tray holds 2 of these 4 objects")
    assert not (tmp_path / "pddl").exists()
    assert json.loads(path.read_text())["objects"]  # the input is left as it was


def test_an_object_with_another_on_it_is_taken_to_fit_until_it_is_seen() -> None:
    """Varied soak seed 5183: a 32 mm brown block under a 42 mm one measured 48 x 45 mm (a support's footprint
    is at least what it carries), and three brown blocks 'did not fit' a tray that holds them."""
    sc = _scene(3)
    state = build_state(sc)
    with pytest.raises(GoalError, match="holds 2 of these 3 objects"):
        check_capacity(sc, state, parse_instruction("put the green blocks in the red tray", state).atoms)
    top = block("w", "white", (0.15 + 0.07 * 2, -0.02), bottom=CUBE[2], size=CUBE)
    sc2 = scene_from_dict(scene([*_scene_dicts(3), top]))
    state2 = build_state(sc2)
    assert any(a.predicate == "on" and a.args[0] == "white_block" for a in state2.atoms)
    assert check_capacity(sc2, state2, parse_instruction("put the green blocks in the red tray", state2).atoms) == []


def test_room_is_made_for_a_carrier_as_measured() -> None:
    """Varied soak seed 5211: taking the carriers to fit skipped the set-aside that made room for them, and the
    last block found no free spot. They are taken to fit only when no set-aside makes room."""
    top = block("w", "white", (0.15, -0.02), bottom=CUBE[2], size=CUBE)
    sc = scene_from_dict(scene([*_scene_dicts(2, inside=1), top]))
    state = build_state(sc)
    assert any(a.predicate == "on" and a.args[1] == "green_block_1" for a in state.atoms), state.atoms
    goal = parse_instruction("put the green blocks in the red tray", state)
    assert check_capacity(sc, state, goal.atoms) == [Atom(predicate="on_table", args=("white_block_1",))]


def _full_for_the_largest(white_x: float = 0.30) -> Any:
    """A red tray whose white block leaves no spot for the scene's largest block (a 58 mm green one), but
    room for the small red one the goal sends there."""
    return scene_from_dict(scene([
        _turned_tray("t", "red", (0.30, 0.20)), tray("u", "blue", (0.30, -0.22)),
        block("w", "white", (white_x, 0.20), bottom=0.005, size=CUBE),
        block("g", "green", (0.15, 0.0), size=(0.058, 0.058, 0.05)),
        block("p", "red", (0.20, 0.0), size=(0.032, 0.032, 0.03))]))


def test_a_tray_with_room_for_what_the_goal_sends_has_room_in_the_plans_state() -> None:
    """Seed 5083 of the varied soak: room(T) is judged for the scene's largest objects, so a tray that
    takes the one block the goal sends it started "full"; LPG took a resident out and back to make room,
    and the block it put back found its spot taken. The packing of what really enters says there is room."""
    sc = _full_for_the_largest()
    state = build_state(sc)
    room = Atom(predicate="room", args=("red_tray",))
    assert not state.holds(room)
    goal = parse_instruction("put the red block in the red tray", state)
    plan_state, roomy = make_room(sc, state, goal)
    assert plan_state.holds(room) and roomy.atoms == goal.atoms
    # What does not fit beside the white block still finds the tray without room.
    big = parse_instruction("put the green block in the red tray", state)
    plan_big, roomy_big = make_room(sc, state, big)
    assert not plan_big.holds(room) and roomy_big.atoms[-1] == Atom(predicate="on_table", args=("white_block",))


def test_the_plan_puts_the_block_straight_in_when_it_fits() -> None:
    from plantorv.planning import engines
    from plantorv.planning.solve import plan_goal

    if not engines.installed("lpg"):
        pytest.skip("lpg is not installed")
    sc = _full_for_the_largest()
    state = build_state(sc)
    plan_state, goal = make_room(sc, state, parse_instruction("put the red block in the red tray", state))
    plan = plan_goal(plan_state, goal, planner="lpg", timeout_s=20)
    moved = [a.parameters[1] for a in plan.actions]
    assert moved and set(moved) == {"red_block"}, [(a.name, a.parameters) for a in plan.actions]  # the white block stays


def test_a_resident_the_goal_sends_elsewhere_still_takes_its_room_until_it_leaves() -> None:
    """Seed 5163: the red block the goal sends out of the white tray was left out of the room judgement,
    so the tray got room(T) and the plan put the white box in first, where the red block still stood."""
    sc = scene_from_dict(scene([
        _turned_tray("t", "red", (0.30, 0.20)), tray("u", "blue", (0.30, -0.22)),
        block("w", "white", (0.30, 0.20), bottom=0.005, size=(0.12, 0.07, 0.04)),
        block("p", "red", (0.20, 0.0), size=(0.032, 0.032, 0.03))]))
    state = build_state(sc)
    room = Atom(predicate="room", args=("red_tray",))
    goal = parse_instruction("put the red block in the red tray and the white block in the blue tray", state)
    assert Atom(predicate="in", args=("white_block", "blue_tray")) in goal.atoms
    plan_state, _ = make_room(sc, state, goal)
    assert not plan_state.holds(room)  # the white block is in the way until the plan takes it out
