"""Blocks standing in a tray of their own colour (near a wall, in a corner, side by side) are found as
objects of their own, and the tray too; an empty tray gains no phantom object from its rim.

The two JSON worlds are closed-loop states in which the robot had just sorted the blocks (before the
fix the red, green and second blue block, and the pink block in the pink tray, were merged into their tray).
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from plantorv.evaluation.simscore import Score
from plantorv.sim.world import World
from tests.perception.perception_simworld import perceive_world

DATA = Path(__file__).parent / "data"


def _score(world: World, scale: float) -> tuple[Score, int]:
    sc, scene = perceive_world(world, scale)
    return sc, len(scene.objects)


def _lost(sc: Score) -> list[str]:
    return [f"{m.gt_id} (iou {m.iou:.2f})" for m in sc.matches if m.pred_id is None or not m.tag_ok]


def _one_block_in_tray(color: str, u: float, v: float, yaw_deg: float) -> World:
    """The sorted ``trays`` world with only ``<color>_block`` (4 cm) left, at (u, v) in its tray's frame."""
    w = World.load(DATA / "instray_trays_sorted.json")
    block = f"{color}_block"
    for o in list(w.objects):
        if o.kind == "block" and o.id != block:
            w.remove(o.id)
    tray = w.get(f"{color}_tray")
    c, s = math.cos(tray.yaw), math.sin(tray.yaw)
    w.move(block, tray.x + u * c - v * s, tray.y + u * s + v * c, tray.yaw + math.radians(yaw_deg))
    return w


def test_sorted_trays_every_block_found_half_resolution() -> None:
    # Red in red, green in green, two blue blocks 9 mm apart in the blue tray.
    sc, _ = _score(World.load(DATA / "instray_trays_sorted.json"), 0.5)
    assert _lost(sc) == []


def test_random_scene_pink_block_in_pink_tray_full_resolution() -> None:
    sc, _ = _score(World.load(DATA / "instray_random_pink.json"), 1.0)
    found = {m.gt_id for m in sc.matches if m.pred_id is not None and m.tag_ok}
    assert {"pink_block", "pink_tray"} <= found, _lost(sc)


# Inner half extents of the 16 × 12 cm tray are 7.5 × 5.5 cm; a 4 cm block 1.5 cm from a wall sits 4 cm /
# 2 cm off centre. These cases all lost the block before the fix.
@pytest.mark.parametrize(("color", "u", "v", "yaw_deg"), [
    ("red", -0.04, 0.0, 0.0),
    ("red", -0.035, -0.015, 30.0),
    ("blue", 0.04, 0.0, 0.0),
    ("blue", 0.0, -0.02, 0.0),
    ("blue", 0.035, 0.015, 30.0),
])
def test_block_near_wall_of_same_colour_tray(color: str, u: float, v: float, yaw_deg: float) -> None:
    sc, _ = _score(_one_block_in_tray(color, u, v, yaw_deg), 0.5)
    assert _lost(sc) == []


def test_empty_trays_gain_no_object_from_their_rims() -> None:
    w = World.load(DATA / "instray_trays_sorted.json")
    for o in list(w.objects):
        if o.kind == "block":
            w.remove(o.id)
    sc, n = _score(w, 0.5)
    assert _lost(sc) == []
    assert n == 3


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_block_against_the_outside_of_a_tray_of_its_colour_leaves_the_trays_outline_alone(side: float) -> None:
    # Varied soak seed 5031: the tray's mask held a sliver of the foot of a blue block standing against it,
    # its rectangle grew 43 mm towards the block, and the block on the table was "in" the tray.
    w = World.load(DATA / "instray_trays_sorted.json")
    for o in list(w.objects):
        if o.kind == "block" and o.id != "blue_block":
            w.remove(o.id)
    tray = w.get("blue_tray")
    c, s = math.cos(tray.yaw), math.sin(tray.yaw)
    d = side * (tray.size_m[1] / 2.0 + 0.021)  # 1 mm from the outside of a long wall
    w.move("blue_block", tray.x - d * s, tray.y + d * c, tray.yaw)
    assert w.get("blue_block").support == "table"
    sc, scene = perceive_world(w, 1.0)
    seen = scene.get(next(m.pred_id for m in sc.matches if m.gt_id == "blue_tray" and m.pred_id))
    assert seen.footprint_m is not None and seen.position_base_m is not None
    assert seen.footprint_m[0] == pytest.approx(max(tray.size_m[:2]), abs=0.005)
    assert seen.footprint_m[1] == pytest.approx(min(tray.size_m[:2]), abs=0.005)  # was 11-12 mm wider
    assert math.hypot(seen.position_base_m[0] - tray.x, seen.position_base_m[1] - tray.y) < 0.004  # was 6-8 mm off
    from plantorv.knowledge.facts import build_kb

    state = build_kb(scene).state
    assert not any(a.predicate == "in" and a.args[1] == "blue_tray" for a in state.atoms), state.atoms
