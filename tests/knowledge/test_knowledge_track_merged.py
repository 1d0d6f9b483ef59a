"""The robot's record against masks that hold two of its objects: a stack it built seen as one object or
with misread colours (knowledge.track_stacks), two blocks it left in a tray seen as one
(knowledge.track_trays)."""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import pytest

from plantorv.io.scenefile import scene_from_dict
from plantorv.knowledge.facts import build_kb
from plantorv.knowledge.track_stacks import resolve_stacks
from plantorv.knowledge.track_trays import resolve_trays
from plantorv.model.mask import RLEMask
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import Atom
from tests.knowledge.knowledge_catalogue import BLOCK, block, scene, tray


def _scene(objects: list[dict[str, Any]]) -> Scene:
    return scene_from_dict(scene(objects))


def _atom(text: str) -> Atom:
    pred, rest = text.rstrip(")").split("(")
    return Atom(predicate=pred, args=tuple(rest.split(",")))


H = BLOCK[2]
BEFORE = [tray("t1", "blue", (0.30, 0.15)), block("w", "white", (0.25, -0.10)), block("r", "red", (0.20, 0.05))]
STACKED = {_atom("on(red_block,white_block)"), _atom("on_table(white_block)")}


def _stacks(after_objects: list[dict[str, Any]], final: set[Atom] = STACKED, moved: frozenset[str] = frozenset({"red_block"}),
            placed: dict[str, tuple[float, float, float, float, float]] | None = None) -> tuple[Scene, list[str]]:
    before_scene = _scene(BEFORE)
    after = _scene(after_objects)
    return resolve_stacks(before_scene, build_kb(before_scene).state, after, build_kb(after).state, final,
                          moved=set(moved), placed=placed)


@pytest.mark.parametrize("seen_as", ["red", "white"])
def test_one_mask_as_tall_as_the_stack_the_robot_built_is_both_blocks(seen_as: str) -> None:
    tall = block("m", seen_as, (0.252, -0.098), size=(0.04, 0.04, 2 * H))
    fixed, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), tall])
    assert len(notes) == 1 and "red_block on white_block" in notes[0]
    objs = {o.id: o for o in fixed.objects}
    assert objs["m"].tag == "red block" and objs["m"].size_m is not None
    assert objs["m"].size_m[2] == pytest.approx(H, abs=1e-6)
    restored = [o for o in fixed.objects if o.id not in ("t1", "m")]
    assert [o.tag for o in restored] == ["white block"] and restored[0].position_base_m == pytest.approx((0.25, -0.10, H / 2))
    atoms = set(build_kb(fixed).state.atoms)
    assert _atom("on(red_block,white_block)") in atoms


def test_a_tower_base_the_robot_put_down_first_is_expected_where_it_put_it() -> None:
    tall = block("m", "red", (0.181, 0.021), size=(0.04, 0.04, 2 * H))
    put = {"white_block": (0.18, 0.02, 0.0, H, 0.3)}  # unstacked and put down there, then built on
    fixed, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), tall], moved=frozenset({"red_block", "white_block"}), placed=put)
    assert len(notes) == 1 and "where the robot put it" in notes[0]
    white = next(o for o in fixed.objects if o.tag == "white block")
    assert white.position_base_m == pytest.approx((0.18, 0.02, H / 2)) and white.mask is None
    assert white.footprint_yaw_rad == pytest.approx(0.3)
    assert _atom("on(red_block,white_block)") in set(build_kb(fixed).state.atoms)
    _, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), tall], moved=frozenset({"red_block", "white_block"}))
    assert notes == []  # moved, and execution did not say where: nothing to expect


def test_a_stack_the_robot_did_not_build_is_not_re_read() -> None:
    tall = block("m", "red", (0.252, -0.098), size=(0.04, 0.04, 2 * H))
    fixed, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), tall], moved=frozenset())
    assert notes == [] and len(fixed.objects) == 2


def test_a_stack_read_with_the_lower_block_in_the_upper_ones_colour_is_set_right() -> None:
    # the white block's shaded sides read black, and so does the black block on it: both "black"
    fixed, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), block("lo", "red", (0.251, -0.10)),
                            block("up", "red", (0.251, -0.10), bottom=H)])
    assert len(notes) == 1 and "taken as white_block under red_block" in notes[0]
    objs = {o.id: o for o in fixed.objects}
    assert (objs["lo"].tag, objs["up"].tag) == ("white block", "red block")
    assert _atom("on(red_block,white_block)") in set(build_kb(fixed).state.atoms)


def test_a_photo_that_shows_the_stack_as_built_is_left_alone() -> None:
    after = [tray("t1", "blue", (0.30, 0.15)), block("lo", "white", (0.251, -0.10)),
             block("up", "red", (0.251, -0.10), bottom=H)]
    fixed, notes = _stacks(after)
    assert notes == [] and [o.tag for o in fixed.objects] == ["blue tray", "white block", "red block"]


def test_a_tall_object_of_another_height_is_not_taken_for_the_stack() -> None:
    fixed, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), block("m", "red", (0.25, -0.10), size=(0.04, 0.04, 0.12))])
    assert notes == [] and len(fixed.objects) == 2


# -- two blocks in a tray, one behind the other in the camera's line of sight ----------------------------

def _rig_scene() -> Scene:
    from plantorv.sim.rig import default_rig

    return Scene.model_validate({"image_size": {"width": 1920, "height": 1080}, "rig": default_rig().model_dump()})


def _hull_mask(sc: Scene, lo: tuple[float, float, float], hi: tuple[float, float, float]) -> np.ndarray:
    assert sc.rig is not None and sc.rig.T_base_camera is not None
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uv = sc.rig.color.project(sc.rig.T_base_camera.inverse().apply(corners))
    m = np.zeros((sc.image_size.height, sc.image_size.width), np.uint8)
    cv2.fillConvexPoly(m, cv2.convexHull(uv.astype(np.int32)), 1)
    return m.astype(bool)


FLOOR_Z = 0.005
TRUE_XY = [(0.27, 0.0), (0.33, 0.0)]  # 2 cm apart, along the line of sight of the sim camera (it looks down -x)


def _merged_in_tray(length_m: float = 0.10) -> tuple[Scene, Scene]:
    rig_scene = _rig_scene()
    masks = [_hull_mask(rig_scene, (x - 0.02, y - 0.02, FLOOR_Z), (x + 0.02, y + 0.02, FLOOR_Z + H)) for x, y in TRUE_XY]
    union = masks[0] | masks[1]
    vv, uu = np.nonzero(union)
    merged = SceneObject(
        id="m", tag="yellow block", attributes={"color": "yellow", "shape": "block"},  # type: ignore[arg-type]
        bbox=(int(uu.min()), int(vv.min()), int(np.ptp(uu)) + 1, int(np.ptp(vv)) + 1),
        centroid_px=(float(uu.mean()), float(vv.mean())), depth_method="mask-median",
        position_base_m=(0.30, 0.0, FLOOR_Z + H / 2), size_m=(length_m, 0.04, H), footprint_m=(length_m, 0.04),
        footprint_yaw_rad=0.0, mask=RLEMask.encode(union))
    t = _scene([tray("t", "red", (0.30, 0.0))]).objects[0]
    after = rig_scene.model_copy(update={"objects": (t, merged)})
    before = _scene([tray("t", "red", (0.30, 0.0)), block("y1", "yellow", (0.20, 0.20)), block("y2", "yellow", (0.20, -0.20))])
    return before, after


LEFT_BOTH = {_atom("in(yellow_block_1,red_tray)"), _atom("in(yellow_block_2,red_tray)")}


def test_a_mask_as_long_as_two_blocks_the_robot_left_in_a_tray_is_two() -> None:
    before, after = _merged_in_tray()
    fixed, notes = resolve_trays(before, build_kb(before).state, after, build_kb(after).state, LEFT_BOTH)
    assert len(notes) == 1 and "counted as two" in notes[0]
    parts = sorted((o for o in fixed.objects if o.tag == "yellow block"), key=lambda o: (o.position_base_m or (0,))[0])
    assert len(parts) == 2
    for part, (x, y) in zip(parts, TRUE_XY, strict=True):
        assert part.position_base_m is not None and part.mask is not None
        assert part.position_base_m[0] == pytest.approx(x, abs=0.01) and part.position_base_m[1] == pytest.approx(y, abs=0.01)
    a, b = (p.mask.decode() for p in parts if p.mask is not None)
    assert not np.any(a & b) and int(a.sum() + b.sum()) == after.objects[1].mask.area  # type: ignore[union-attr]
    state = build_kb(fixed).state
    assert sum(1 for x in state.atoms if x.predicate == "in" and x.args[1] == "red_tray") == 2


def test_a_tray_the_photo_counts_right_or_a_mask_too_long_for_two_is_left_alone() -> None:
    before, after = _merged_in_tray(length_m=0.16)  # longer than two blocks with the widest gap between
    fixed, notes = resolve_trays(before, build_kb(before).state, after, build_kb(after).state, LEFT_BOTH)
    assert notes == [] and fixed is after
    before, after = _merged_in_tray()
    one = {_atom("in(yellow_block_1,red_tray)")}
    fixed, notes = resolve_trays(before, build_kb(before).state, after, build_kb(after).state, one)
    assert notes == [] and fixed is after


def test_one_mask_for_a_stack_whose_upper_block_first_measured_taller_is_both_blocks() -> None:
    # Seed 5093: the orange block first stood on a block hidden under it and measured 2H tall; stacked on
    # the blue block it is seen as one mask from the table to H + its own height.
    before_scene = _scene([tray("t1", "blue", (0.30, 0.15)), block("w", "white", (0.25, -0.10)),
                           block("r", "red", (0.20, 0.05), size=(0.04, 0.04, 2 * H))])
    after = _scene([tray("t1", "blue", (0.30, 0.15)), block("m", "red", (0.252, -0.098), size=(0.04, 0.04, 2 * H))])
    fixed, notes = resolve_stacks(before_scene, build_kb(before_scene).state, after, build_kb(after).state, STACKED,
                                  moved={"red_block"})
    assert len(notes) == 1
    objs = {o.id: o for o in fixed.objects}
    assert objs["m"].size_m is not None and objs["m"].size_m[2] == pytest.approx(H, abs=1e-6)
    assert _atom("on(red_block,white_block)") in set(build_kb(fixed).state.atoms)


def test_a_block_out_of_sight_under_the_one_the_robot_put_on_it_is_kept() -> None:
    # Seed 5093: a narrow block under a wider one shows nothing of its own; the wider one rests at its top.
    up = block("up", "red", (0.251, -0.10), bottom=H)
    fixed, notes = _stacks([tray("t1", "blue", (0.30, 0.15)), up])
    assert len(notes) == 1 and "out of sight" in notes[0]
    assert sorted(o.tag for o in fixed.objects) == ["blue tray", "red block", "white block"]
    assert _atom("on(red_block,white_block)") in set(build_kb(fixed).state.atoms)
    low = block("up", "red", (0.251, -0.10), bottom=0.0)  # on the table: nothing holds it up
    assert _stacks([tray("t1", "blue", (0.30, 0.15)), low])[1] == []
    seen = [tray("t1", "blue", (0.30, 0.15)), block("w2", "white", (0.10, 0.20)), up]  # the white block is elsewhere
    assert _stacks(seen)[1] == []
