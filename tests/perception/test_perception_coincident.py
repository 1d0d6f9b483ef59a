"""One volume, one object (:mod:`plantorv.perception.coincident`): of two masks grounded in the same box,
the less certain goes; stacks, trays and an object inside a larger one are left alone.

Seed 5033 of the varied soak: a strip of a green tray along a stack's edge took the stack's depth from
mixed pixels and became a "green block" inside the pink one (confidence 0.19 against 0.75); the phantom
"carried" the black block, so the pink one seemed hemmed and the goal was refused.
"""

from __future__ import annotations

from plantorv.perception.coincident import coincident, volume_iou
from plantorv.perception.geometry import Measure
from plantorv.perception.grounding import Grounded


def _g(cx: float, cy: float, side: float, bottom: float, top: float, angle: float = 0.0) -> Grounded:
    m = Measure(n_points=500, top_m=top, low_m=bottom, center_ab=(cx, cy), size_ab=(side, side), angle_deg=angle,
                top_center_ab=(cx, cy), top_fill=1.0, floor_m=None)
    return Grounded(bbox=(0, 0, 1, 1), centroid_px=(0.0, 0.0), depth_mm=800.0, depth_method="mask-median",
                    depth_spread_mm=1.0, confidence=0.5, measure=m, bottom_m=bottom)


def test_two_masks_in_one_box_keep_the_more_confident() -> None:
    pink, phantom = _g(0.0, 0.0, 0.036, 0.040, 0.080), _g(0.002, 0.001, 0.040, 0.040, 0.076, angle=7.0)
    assert volume_iou(pink, phantom) > 0.6
    assert coincident([phantom, pink], [0.19, 0.75], [False, False]) == [1]
    assert coincident([pink, phantom], [0.75, 0.19], [False, False]) == [0]


def test_stacked_blocks_side_by_side_blocks_and_trays_are_kept() -> None:
    low, high = _g(0.0, 0.0, 0.05, 0.0, 0.05), _g(0.0, 0.0, 0.04, 0.05, 0.09)
    beside = _g(0.06, 0.0, 0.05, 0.0, 0.05)
    tray, inside = _g(0.0, 0.0, 0.065, 0.0, 0.04), _g(0.0, 0.0, 0.055, 0.005, 0.045)
    assert volume_iou(low, high) == 0.0 and volume_iou(low, beside) == 0.0
    assert coincident([low, high, beside], [0.5, 0.4, 0.3], [False] * 3) == [0, 1, 2]
    # A block filling a tray's box is in it, not the tray seen twice.
    assert volume_iou(tray, inside) > 0.5
    assert coincident([tray, inside], [0.3, 0.8], [True, False]) == [0, 1]


def test_a_small_object_inside_a_large_box_is_kept() -> None:
    box, small = _g(0.0, 0.0, 0.10, 0.0, 0.08), _g(0.0, 0.0, 0.04, 0.0, 0.04)
    assert volume_iou(box, small) < 0.1
    assert coincident([box, small], [0.9, 0.2], [False, False]) == [0, 1]


def test_the_sliver_of_a_tray_along_a_stack_is_no_block() -> None:
    from plantorv.sim.scenes import random_world
    from tests.perception.perception_simworld import perceive_world

    w = random_world(5033, 1)
    sc, scene = perceive_world(w, 1.0, seed=1)
    blocks = [o for o in scene.objects if o.attributes.shape != "tray"]
    pairs = [(a.id, b.id) for i, a in enumerate(blocks) for b in blocks[i + 1:]
             if a.position_base_m and b.position_base_m and a.size_m and b.size_m
             and abs(a.position_base_m[0] - b.position_base_m[0]) < 0.01 and abs(a.position_base_m[1] - b.position_base_m[1]) < 0.01
             and abs(a.position_base_m[2] - b.position_base_m[2]) < min(a.size_m[2], b.size_m[2]) / 2]
    assert not pairs, pairs  # before: a "green block" inside the pink one
    assert sc.recall == 1.0 and len(scene.objects) == len(sc.matches)
