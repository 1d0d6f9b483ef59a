"""Footprints cut by an occluder (:mod:`plantorv.perception.occlusion`) and grasps that never close across them.

Varied soak seed 5219: a 40 x 46 mm purple block half behind a white bottle measured 43 x 19 mm; the fingers,
opened across the 19 mm, came down on its top three times (protective stops).
"""

from __future__ import annotations

import math

import pytest

from plantorv.geometry.grasping import ObjectPose, find_grasp, wrap_yaw
from tests.perception.perception_simworld import perceive_world


def test_a_block_half_behind_a_bottle_has_its_cut_extent_flagged() -> None:
    from plantorv.sim.scenes import random_world

    w = random_world(5219, 1)
    sc, scene = perceive_world(w, 1.0, seed=5220)
    purple = scene.get(next(m.pred_id for m in sc.matches if m.gt_id == "purple_block"))
    assert purple.footprint_m is not None and min(purple.footprint_m) < 0.03  # measured short: the bottle hides it
    assert purple.footprint_cut == (False, True)
    # The objects nothing taller stands in front of are not cut.
    free = [scene.get(m.pred_id) for m in sc.matches if m.gt_id in ("yellow_block", "orange_block", "white_block")]
    assert free and all(o.footprint_cut == (False, False) for o in free)


def test_a_lone_block_is_not_cut() -> None:
    from plantorv.sim.objects import PALETTE, SimObject
    from plantorv.sim.world import World

    w = World(name="lone")
    w.add(SimObject(id="b", name="red block", kind="block", color="red", rgb=PALETTE["red"], size_m=(0.045, 0.04, 0.04)),
          0.28, 0.02, 0.3)
    w.add(SimObject(id="c", name="blue block", kind="block", color="blue", rgb=PALETTE["blue"], size_m=(0.04, 0.04, 0.04)),
          0.30, -0.15, 0.0)
    _, scene = perceive_world(w, 1.0, seed=3)
    assert scene.objects and all(o.footprint_cut == (False, False) for o in scene.objects)


def _pose(width_cut: bool = False, length_cut: bool = False, width: float = 0.019, length: float = 0.043) -> ObjectPose:
    return ObjectPose("p", "block", (0.22, -0.20, 0.034), 0.5, width, length, 0.034, width_cut=width_cut, length_cut=length_cut)


def test_the_fingers_close_across_a_cut_extent_only_when_nothing_else_is_clear() -> None:
    plain, _ = find_grasp(_pose(), [], 0.02)
    assert plain is not None and plain.across_m == pytest.approx(0.019)  # across the narrow side, as usual
    cut, _ = find_grasp(_pose(width_cut=True), [], 0.02)
    assert cut is not None and cut.across_m == pytest.approx(0.043)
    assert abs(wrap_yaw(cut.yaw - (0.5 + math.pi / 2), math.pi)) < 1e-6
    # A near-square block whose long extent is cut: only across the width, never across the cut extent.
    sq = _pose(length_cut=True, width=0.040, length=0.042)
    grasps = find_grasp(sq, [], 0.02)[0]
    assert grasps is not None and grasps.across_m == pytest.approx(0.040)
    # Varied soak seed 5147: a flag can be wrong. With a neighbour against both short faces, the only clear
    # grasp is across the cut extent, and it is still found (the block was hemmed otherwise).
    wall = [ObjectPose(n, "block", (0.22 + k * 0.045 * math.cos(0.5), -0.20 + k * 0.045 * math.sin(0.5), 0.04), 0.5,
                       0.03, 0.03, 0.04) for n, k in (("w1", 1), ("w2", -1))]
    hemmed, _ = find_grasp(_pose(width_cut=True), wall, 0.02)
    assert hemmed is not None and hemmed.across_m == pytest.approx(0.019)


def test_a_cut_width_whose_length_the_stroke_cannot_take_is_still_gripped_across_the_width() -> None:
    grasp, _ = find_grasp(_pose(width_cut=True, width=0.03, length=0.12), [], 0.02)
    assert grasp is not None and grasp.across_m == pytest.approx(0.03)
