"""Room in trays: the free-spot grid search, and room(T) / room_known(T) in the knowledge base."""

from __future__ import annotations

import json
import math

import pytest

from plantorv.errors import GoalError
from plantorv.io.scenefile import load_scene, scene_from_dict
from plantorv.knowledge import spots
from plantorv.knowledge.facts import build_kb, build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.model.symbolic import ROOM_KNOWN, Atom
from tests.knowledge.knowledge_catalogue import SCENES

TRAY = ((0.30, 0.20), (0.16, 0.12))  # centre, axis-aligned 16 x 12 cm: a 15 x 11 cm floor
BLOCK = (0.04, 0.04)


def _floor(yaw_deg: float = 0.0) -> spots.Floor:
    (cx, cy), (L, W) = TRAY  # noqa: N806
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return spots.tray_floor((cx, cy), (L * c + W * s, L * s + W * c), (L, W))


def _block_at(x: float, y: float, side: float = 0.04) -> spots.Box:
    return spots.Box(x, y, side, side)


def test_clearance_covers_every_grip_of_a_square_block_but_only_the_short_grip_of_a_long_one() -> None:
    # 40 mm + 2 x (5 travel + 10 finger + 5 margin) on both axes: the executor may grip either pair of faces
    assert spots.clearance(BLOCK) == pytest.approx((0.08, 0.08))
    # a 100 x 55 mm charger can only be gripped across its 55 mm side: fingers along its long faces
    assert spots.clearance((0.10, 0.055)) == pytest.approx((0.11, 0.095))


def test_empty_tray_has_room() -> None:
    found = spots.free_spots(_floor(), [], BLOCK)
    assert found and spots.has_room(_floor(), [], BLOCK)
    for sp in found:  # every spot keeps the object and the fingers on the floor
        assert abs(sp.x - 0.30) + 0.04 <= 0.075 + 1e-9 and abs(sp.y - 0.20) + 0.04 <= 0.055 + 1e-9


def test_block_at_the_centre_leaves_no_room() -> None:
    assert not spots.has_room(_floor(), [_block_at(0.30, 0.20)], BLOCK)
    assert not spots.has_room(_floor(), [_block_at(0.30, 0.20, 0.045)], (0.045, 0.045))


def test_block_pushed_to_one_end_leaves_room_at_the_other() -> None:
    pushed = _block_at(0.30 - 0.075 + 0.02, 0.20)  # touching the inner wall at the -x end
    found = spots.free_spots(_floor(), [pushed], BLOCK)
    assert found and all(sp.x - 0.04 >= pushed.cx + 0.02 - 1e-9 for sp in found)
    assert spots.free_spots(_floor(), [pushed], BLOCK) == found  # deterministic, in x-then-y order
    assert [(s.x, s.y) for s in found] == sorted((s.x, s.y) for s in found)


def test_small_tray_has_no_room_even_empty_and_a_long_object_may_turn() -> None:
    small = spots.tray_floor((0.0, 0.0), (0.085, 0.085))  # a 75 mm floor: the 80 mm square does not fit
    assert not spots.has_room(small, [], BLOCK)
    long_tray = spots.tray_floor((0.0, 0.0), (0.12, 0.20))  # long side along y
    found = spots.free_spots(long_tray, [], (0.10, 0.055))
    assert found and all(not s.long_along_x for s in found)


def test_turned_tray_is_read_both_ways() -> None:
    f = _floor(8.0)
    assert math.degrees(f.yaw_rad) == pytest.approx(8.0, abs=0.5)
    assert f.half_long == pytest.approx(0.075) and f.half_short == pytest.approx(0.055)
    # the +8° and -8° readings share the same box, so only spots inside both count: fewer than unturned
    assert 0 < len(spots.free_spots(f, [], BLOCK)) < len(spots.free_spots(_floor(), [], BLOCK))
    # at 45° the two readings overlap too little for an 80 mm square
    assert not spots.has_room(_floor(45.0), [], BLOCK)


def test_typical_footprint_is_the_lower_median() -> None:
    assert spots.typical_footprint([(0.1, 0.055), (0.04, 0.04), (0.045, 0.045)]) == (0.045, 0.045)
    assert spots.typical_footprint([(0.04, 0.05), (0.1, 0.1)]) == (0.05, 0.04)
    assert spots.typical_footprint([]) is None


def test_trays_demo_red_tray_is_full_the_others_have_room() -> None:
    from plantorv.sim.scene import load_scene_or_sim

    kb = build_kb(load_scene_or_sim("sim:demo:trays"))
    assert kb.rooms == {"blue_tray": True, "green_tray": True, "red_tray": False}
    rooms = {a.args[0] for a in kb.state.atoms if a.predicate == "room"}
    assert rooms == {"blue_tray", "green_tray"}
    assert {a.args[0] for a in kb.state.derived if a.predicate == ROOM_KNOWN} == {"red_tray", "blue_tray", "green_tray"}
    text = kb.text()
    assert "room_known(red_tray)." in text and "room(red_tray)" not in text and "room(blue_tray)." in text
    from plantorv.knowledge.asp import solve

    assert solve(text, rule_files=()).satisfiable  # still one clingo-readable program


def test_scene_file_block_in_tray_and_no_geometry_means_unmeasured() -> None:
    data = json.loads((SCENES / "block_in_tray.json").read_text())
    kb = build_kb(scene_from_dict(data))
    assert set(kb.rooms) == {o.symbol for o in kb.state.objects if o.type == "tray"}
    for o in data["objects"]:  # no positions: nothing to measure, so no tray is known to be full
        o["position_base_m"] = o["position_camera_m"] = None
    state = build_state(scene_from_dict(data))
    assert not [a for a in state.derived if a.predicate == ROOM_KNOWN]
    assert not [a for a in state.atoms if a.predicate == "room"]


def test_collective_phrase_leaves_ungraspable_objects_out_named_ones_stay() -> None:
    s = build_state(load_scene(SCENES / "two_red_blocks.json"))
    goal = parse_instruction("put each object in the red tray", s)
    assert [str(a) for a in goal.atoms] == ["in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]
    assert "big_box left out: not graspable (too wide for the 2F-85)" in goal.notes
    assert "blue_block left out: not graspable (its depth is uncertain)" in goal.notes
    assert "green_block left out: not graspable (out of reach)" in goal.notes
    sort = parse_instruction("sort the objects by colour", s)
    assert [str(a) for a in sort.atoms] == ["in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]
    named = parse_instruction("put the big box in the red tray", s)
    assert named.atoms == (Atom(predicate="in", args=("big_box", "red_tray")),)  # planning says why not
    with pytest.raises(GoalError, match="none of 'the green blocks' can be grasped: green_block: out of reach"):
        parse_instruction("put the green blocks in the red tray", s)


def test_matching_collective_leaves_out_an_ungraspable_object_that_has_a_tray() -> None:
    from plantorv.sim.scene import load_scene_or_sim

    scene = load_scene_or_sim("sim:demo:trays")
    objs = tuple(o.model_copy(update={"depth_spread_mm": 40.0}) if o.id == "blue_block_2" else o for o in scene.objects)
    s = build_state(scene.model_copy(update={"objects": objs}))
    goal = parse_instruction("put blocks in matching trays", s)
    assert Atom(predicate="in", args=("blue_block_2", "blue_tray")) not in goal.atoms
    assert Atom(predicate="in", args=("blue_block_1", "blue_tray")) in goal.atoms
    assert "blue_block_2 left out: not graspable (its depth is uncertain)" in goal.notes


def test_explain_and_facts_say_which_tray_is_full(cli) -> None:  # type: ignore[no-untyped-def]
    r = cli("explain", "sim:demo:trays", "put blocks in matching trays")
    assert r.code == 0, r.err
    assert "red_tray has no free spot for a 40x40 mm object and the fingers; in it: blue_block_2" in r.out
    assert "blue_tray has a free spot" in r.out
    f = cli("facts", "sim:demo:trays")
    assert f.code == 0 and "room_known(red_tray).\n" in f.out and "room(blue_tray)." in f.out


def test_a_known_turn_leaves_the_whole_floor_usable() -> None:
    import math

    from plantorv.knowledge import spots

    # a 16.7 x 10.5 cm tray turned 57°: under both readings of an unknown turn almost nothing fits,
    # with the turn known a 41 mm block and its fingers do
    yaw = math.radians(57)
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    box = (0.167 * c + 0.105 * s, 0.167 * s + 0.105 * c)
    unknown = spots.tray_floor((0.1, 0.2), box, (0.167, 0.105))
    assert not spots.has_room(unknown, [], (0.041, 0.041))
    assert spots.has_room_turned((0.1, 0.2), (0.167, 0.105), yaw, [], (0.041, 0.041))
    # an obstacle at the tray centre still blocks it
    assert not spots.has_room_turned((0.1, 0.2), (0.167, 0.105), yaw, [spots.Box(0.1, 0.2, 0.05, 0.05)], (0.041, 0.041))
