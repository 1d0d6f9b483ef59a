"""Re-identification after acting (the robot's record against a photo's colour reading) and carrying a
goal over to a later photo's symbols."""

from __future__ import annotations

from typing import Any

from plantorv.io.scenefile import scene_from_dict
from plantorv.knowledge.facts import build_kb
from plantorv.knowledge.track import carry_goal, expected_places, reidentify
from plantorv.model.scene import Scene
from plantorv.model.symbolic import Atom
from tests.knowledge.knowledge_catalogue import BLOCK, block, obj, scene, tray


def _scene(objects: list[dict[str, Any]]) -> Scene:
    return scene_from_dict(scene(objects))


def _atom(text: str) -> Atom:
    pred, rest = text.rstrip(")").split("(")
    return Atom(predicate=pred, args=tuple(rest.split(",")))


BEFORE = [tray("t1", "blue", (0.30, 0.15)), block("w", "white", (0.25, -0.10)), block("r", "red", (0.20, 0.05))]


def _after(lower_tag: str = "black", lower_xy: tuple[float, float] = (0.252, -0.101)) -> list[dict[str, Any]]:
    # The red block now stands on the white one, whose shaded sides read as another colour.
    return [tray("t1", "blue", (0.30, 0.15)), block("w2", lower_tag, lower_xy),
            block("r2", "red", (0.25, -0.10), bottom=BLOCK[2])]


def test_a_block_read_as_another_colour_where_the_record_puts_it_is_that_block() -> None:
    before = build_kb(_scene(BEFORE)).state
    after_scene = _scene(_after())
    after = build_kb(after_scene).state
    final = {_atom("on(red_block,white_block)"), _atom("on_table(white_block)")}
    fixed, notes = reidentify(before, after_scene, after, final, moved={"red_block"})
    assert len(notes) == 1 and "w2" in notes[0] and "white_block" in notes[0]
    renamed = {o.id: o for o in fixed.objects}["w2"]
    assert renamed.tag == "white block" and renamed.attributes.color == "white"
    state = build_kb(fixed).state
    assert _atom("on(red_block,white_block)") in set(state.atoms)


def test_no_rename_away_from_where_the_object_was_left() -> None:
    before = build_kb(_scene(BEFORE)).state
    after_scene = _scene(_after(lower_xy=(0.25, -0.16)))  # 6 cm from where the white block stood
    after = build_kb(after_scene).state
    fixed, notes = reidentify(before, after_scene, after, set(), moved={"red_block"})
    assert notes == [] and fixed is after_scene


def test_a_photo_that_agrees_with_the_record_is_left_alone() -> None:
    before = build_kb(_scene(BEFORE)).state
    after_scene = _scene(_after(lower_tag="white"))
    after = build_kb(after_scene).state
    fixed, notes = reidentify(before, after_scene, after, set(), moved={"red_block"})
    assert notes == [] and fixed is after_scene


def test_a_tray_lets_a_moved_object_be_anywhere_on_its_floor() -> None:
    before = build_kb(_scene(BEFORE)).state
    places = expected_places(before, {_atom("in(red_block,blue_tray)")}, moved={"red_block"})
    (x, y), radius = places["red_block"]
    assert (x, y) == (0.30, 0.15) and 0.12 < radius < 0.13  # half the tray's diagonal
    assert places["white_block"][1] == 0.03


def test_an_unknown_object_where_a_known_one_stood_is_that_one() -> None:
    before = build_kb(_scene(BEFORE)).state
    objs = _after()
    objs[1] = obj("w2", "Unknown object", (0.251, -0.099), 0.0, BLOCK, shape="cylinder")
    after_scene = _scene(objs)
    fixed, notes = reidentify(before, after_scene, build_kb(after_scene).state, set(), moved={"red_block"})
    assert len(notes) == 1 and {o.id: o for o in fixed.objects}["w2"].tag == "white block"


def test_a_goal_is_carried_to_a_later_photos_symbols() -> None:
    two_reds = [tray("t1", "red", (0.30, 0.15)), block("a", "red", (0.20, 0.0)), block("b", "red", (0.20, 0.10))]
    before = build_kb(_scene(two_reds)).state
    goal = (_atom("in(red_block_1,red_tray)"), _atom("in(red_block_2,red_tray)"))
    # Later: one red block is in the tray already, the other still on the table; one more block elsewhere.
    later = [tray("t9", "red", (0.30, 0.15)), block("c", "red", (0.20, 0.10)), block("d", "red", (0.31, 0.16), bottom=0.005),
             block("e", "green", (0.1, -0.2))]
    after = build_kb(_scene(later)).state
    carried = carry_goal(goal, before, after)
    assert carried is not None
    assert sorted(str(a) for a in carried) == ["in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]
    assert len({a.args[0] for a in carried}) == 2


def test_a_goal_naming_an_object_no_longer_seen_is_not_carried() -> None:
    before = build_kb(_scene(BEFORE)).state
    after = build_kb(_scene([tray("t1", "blue", (0.30, 0.15)), block("r2", "red", (0.2, 0.05))])).state
    assert carry_goal((_atom("on(red_block,white_block)"),), before, after) is None


def test_a_block_read_as_a_box_of_another_colour_where_the_record_puts_it_is_that_block() -> None:
    # Seed 5143 of the varied soak: the white middle block of a tower, in the shade of the block on it, was
    # the "grey box" (a block and a box differ only by a threshold on measured sides).
    before = build_kb(_scene(BEFORE)).state
    objs = _after()
    objs[1] = obj("w2", "grey box", (0.251, -0.099), 0.0, BLOCK, color="grey", shape="box")
    after_scene = _scene(objs)
    fixed, notes = reidentify(before, after_scene, build_kb(after_scene).state, set(), moved={"red_block"})
    assert len(notes) == 1 and {o.id: o for o in fixed.objects}["w2"].tag == "white block"
    objs[1] = obj("w2", "grey cup", (0.251, -0.099), 0.0, BLOCK, color="grey", shape="cylinder")  # not a solid of its kind
    after_scene = _scene(objs)
    assert reidentify(before, after_scene, build_kb(after_scene).state, set(), moved={"red_block"})[1] == []


def test_of_two_objects_where_an_unmoved_block_stood_the_one_on_its_floor_is_it() -> None:
    # Seed 5158: the block the robot put on the lost one stands nearer its centre, but higher up.
    before = build_kb(_scene(BEFORE)).state
    after_scene = _scene([tray("t1", "blue", (0.30, 0.15)), block("w2", "red", (0.254, -0.103)),
                          block("r2", "red", (0.25, -0.10), bottom=BLOCK[2])])
    final = {_atom("on(red_block,white_block)"), _atom("on_table(white_block)")}
    fixed, notes = reidentify(before, after_scene, build_kb(after_scene).state, final, moved={"red_block"})
    assert len(notes) == 1 and notes[0].startswith("w2 ")
    assert {o.id: o.tag for o in fixed.objects} == {"t1": "blue tray", "w2": "white block", "r2": "red block"}
