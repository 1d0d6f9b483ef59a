"""Room in trays: the free-spot grid search, and room(T) / room_known(T) in the knowledge base."""

from __future__ import annotations

import json
import math

import pytest

from plantorv.errors import GoalError
from plantorv.geometry import placing
from plantorv.geometry.footprint import Footprint
from plantorv.geometry.placing import TRAY_WALL_M
from plantorv.io.scenefile import load_scene, scene_from_dict
from plantorv.knowledge import spots
from plantorv.knowledge.facts import build_kb, build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.model.symbolic import ROOM_KNOWN, Atom
from tests.knowledge.knowledge_catalogue import SCENES, full_trays_scene

TRAY = ((0.30, 0.20), (0.16, 0.12))  # centre, 16 x 12 cm: a 15 x 11 cm floor
BLOCK = (0.04, 0.04)
H = 0.04


def _tray(yaw_deg: float = 0.0) -> placing.Tray:
    """The tray turned by ``yaw_deg`` as a box-only scene gives it: searched on the floor of both readings."""
    (cx, cy), (L, W) = TRAY  # noqa: N806
    c, s = abs(math.cos(math.radians(yaw_deg))), abs(math.sin(math.radians(yaw_deg)))
    return spots.unturned_tray((cx, cy), (L * c + W * s, L * s + W * c), (L, W))


def _room(tray: placing.Tray, blocks: list[tuple[float, float, float]], footprint: tuple[float, float] = BLOCK) -> bool:
    walls = spots.tray_obstacles(tray, 0.0, 0.04)
    obs = walls + [placing.Box(Footprint(x, y, side / 2, side / 2, 0.0, False), H) for x, y, side in blocks]
    return spots.room_in_tray(tray, 0.0, obs, footprint, H)


def test_an_unturned_tray_keeps_its_whole_floor_and_a_turned_one_what_both_readings_share() -> None:
    t = _tray()
    assert (t.length_m, t.width_m, t.yaw_rad) == pytest.approx((0.16, 0.12, 0.0))
    t8 = _tray(8.0)  # the +8° and -8° readings share less floor than either
    assert t8.length_m < 0.16 and t8.width_m < 0.12 and t8.length_m * t8.width_m > 0.5 * 0.16 * 0.12
    (cx, cy), (L, W) = TRAY  # noqa: N806
    a, b = L / 2 - TRAY_WALL_M, W / 2 - TRAY_WALL_M
    u, v = t8.length_m / 2 - TRAY_WALL_M, t8.width_m / 2 - TRAY_WALL_M
    for sign in (1, -1):  # the searched floor's corners lie on the real floor under either reading
        c, s = math.cos(math.radians(8 * sign)), math.sin(math.radians(8 * sign))
        for du, dv in ((u, v), (u, -v), (-u, v), (-u, -v)):
            assert abs(du * c + dv * s) <= a + 1e-6 and abs(-du * s + dv * c) <= b + 1e-6
    long_along_y = spots.unturned_tray((0.0, 0.0), (0.12, 0.20))  # no footprint: the box is the outline
    assert long_along_y.yaw_rad == pytest.approx(math.pi / 2) and long_along_y.length_m == pytest.approx(0.20)


def test_empty_tray_has_room_a_centred_block_leaves_none_one_pushed_aside_leaves_some() -> None:
    assert _room(_tray(), [])
    assert not _room(_tray(), [(0.30, 0.20, 0.06)])  # 45 mm either side of a 60 mm block: no 40 mm block fits
    assert _room(_tray(), [(0.30 - 0.075 + 0.03, 0.20, 0.06)])  # pushed to the -x wall: room at the +x end


def test_small_tray_has_no_room_even_empty_and_45_degrees_unknown_leaves_too_little() -> None:
    assert not _room(spots.unturned_tray((0.0, 0.0), (0.07, 0.07)), [])  # a 60 mm floor: block and fingers do not fit
    assert _room(_tray(8.0), [])
    assert not _room(_tray(45.0), [])  # at 45° the two readings share too little floor


def test_the_yaw_from_a_box_is_the_turn_that_explains_it() -> None:
    for deg in (0.0, 8.0, 30.0, 57.0, 90.0):
        c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
        assert math.degrees(spots.yaw_from_box(0.16, 0.12, 0.16 * c + 0.12 * s, 0.16 * s + 0.12 * c)) == pytest.approx(deg, abs=0.5)


def test_typical_footprint_is_the_lower_median() -> None:
    assert spots.typical_footprint([(0.1, 0.055), (0.04, 0.04), (0.045, 0.045)]) == (0.045, 0.045)
    assert spots.typical_footprint([(0.04, 0.05), (0.1, 0.1)]) == (0.05, 0.04)
    assert spots.typical_footprint([]) is None


def test_a_wide_block_in_the_red_tray_fills_it_the_others_have_room() -> None:
    kb = build_kb(full_trays_scene())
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


def test_explain_and_facts_say_which_tray_is_full(cli, tmp_path) -> None:  # type: ignore[no-untyped-def]
    from plantorv.io.scenefile import save_scene

    scene = tmp_path / "scene.json"
    save_scene(full_trays_scene(), scene)
    r = cli("explain", scene, "put blocks in matching trays")
    assert r.code == 0, r.err
    # measured for the largest object that may enter it (the 45 mm green block)
    assert "red_tray has no free spot for a 45x45 mm object and the fingers; in it: blue_block_2" in r.out
    assert "blue_tray has a free spot" in r.out
    f = cli("facts", scene)
    assert f.code == 0 and "room_known(red_tray).  % measured for a 45x45 mm object\n" in f.out and "room(blue_tray)." in f.out


def test_a_known_turn_leaves_the_whole_floor_usable() -> None:
    # a 16.7 x 10.5 cm tray turned 57°: on the floor both readings of an unknown turn share, a 50 mm block
    # and its fingers do not fit; with the turn known (as perception measures it) they do
    yaw = math.radians(57)
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    box = (0.167 * c + 0.105 * s, 0.167 * s + 0.105 * c)
    block = (0.05, 0.05)
    unknown = spots.unturned_tray((0.1, 0.2), box, (0.167, 0.105))
    assert not spots.room_in_tray(unknown, 0.0, spots.tray_obstacles(unknown, 0.0, 0.04), block, H)
    known = placing.Tray(0.1, 0.2, 0.167, 0.105, yaw)
    walls = spots.tray_obstacles(known, 0.0, 0.04)
    assert spots.room_in_tray(known, 0.0, walls, block, H)
    # an obstacle at the tray centre still blocks it
    centre = placing.Box(Footprint(0.1, 0.2, 0.03, 0.03, yaw, False), H)
    assert not spots.room_in_tray(known, 0.0, [*walls, centre], block, H)
