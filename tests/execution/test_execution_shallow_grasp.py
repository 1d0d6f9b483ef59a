"""A block wedged in a tray's corner, standing proud of the rim: no grasp clears the walls at the usual
fingertip depth, so the fingers close higher, over the rim, while at least MIN_FINGER_DEPTH_M of the block
stays between the pads; the place then puts the block's bottom where it belongs (issue #14)."""

from __future__ import annotations

import math

import pytest

from plantorv.geometry.grasping import MIN_FINGER_DEPTH_M, ObjectPose, find_grasp, grasp_depth
from plantorv.geometry.placing import TRAY_WALL_M

RIM_M = 0.04
TRAY = ObjectPose("tray", "tray", (0.30, 0.0, TRAY_WALL_M), 0.0, 0.12, 0.16, RIM_M)


def _wedged(height_m: float) -> ObjectPose:
    """A 45 mm block turned 45° into the tray's corner, its corners on both walls."""
    half_diag = 0.045 * math.sqrt(2) / 2
    x = 0.30 + 0.08 - TRAY_WALL_M - half_diag
    y = 0.06 - TRAY_WALL_M - half_diag
    return ObjectPose("b", "block", (x, y, TRAY_WALL_M + height_m), math.pi / 4, 0.045, 0.045, height_m)


def test_a_block_proud_of_the_rim_is_gripped_above_it() -> None:
    me = _wedged(0.048)  # top 53 mm, 13 mm above the rim
    tip = me.top_m[2] - grasp_depth(me)
    assert tip < RIM_M  # the usual depth reaches down beside the walls
    grasp, hits = find_grasp(me, [me, TRAY], tip)
    assert grasp is not None and grasp.tip_z is not None, hits
    assert RIM_M < grasp.tip_z <= me.top_m[2] - MIN_FINGER_DEPTH_M
    assert any(h.part == "wall" for h in hits)


def test_a_block_barely_above_the_rim_stays_hemmed() -> None:
    me = _wedged(0.04)  # top 45 mm: 5 mm above the rim is too little to hold
    grasp, hits = find_grasp(me, [me, TRAY], me.top_m[2] - grasp_depth(me))
    assert grasp is None and hits


def test_a_free_block_keeps_the_usual_depth() -> None:
    me = ObjectPose("b", "block", (0.30, 0.0, TRAY_WALL_M + 0.05), 0.0, 0.045, 0.045, 0.05)
    grasp, _ = find_grasp(me, [me, TRAY], me.top_m[2] - grasp_depth(me))
    assert grasp is not None and grasp.tip_z is None


def test_the_pick_and_the_place_use_the_shallow_depth(monkeypatch: pytest.MonkeyPatch) -> None:
    from plantorv.execution import primitives
    from plantorv.execution.motion import MotionConfig
    from plantorv.execution.poses import TcpPose
    from plantorv.execution.targets import Belief
    from plantorv.model.plan import MotionStep
    from plantorv.model.symbolic import SymbolicState

    me = _wedged(0.048)
    belief = Belief({"b": me, "tray": TRAY}, {"b_sym": "b", "t_sym": "tray"}, SymbolicState(objects=()))
    cfg = MotionConfig()
    home = TcpPose.top_down(0.25, 0.0, 0.25, 0.0)
    prim = primitives.pick(belief, MotionStep(kind="pick", object="b_sym"), home, cfg)
    close = next(w for w in prim.waypoints if w.name == "descend")
    depth = belief.grasp_depths["b"]
    assert MIN_FINGER_DEPTH_M <= depth < grasp_depth(me)
    assert close.pose is not None and close.pose.position_m[2] == pytest.approx(me.top_m[2] - depth, abs=1e-9)
    monkeypatch.setattr(primitives.placement, "table_spot", lambda *a, **k: primitives.placement.Spot(
        0.25, -0.15, 0.0, 0.0, 0.07))
    assert close.pose is not None
    placed = primitives.place(belief, MotionStep(kind="place", object="b_sym", target_kind="table"), close.pose, cfg)
    release = next(w for w in placed.waypoints if w.name == "descend")
    # fingertips at the block's bottom + its height − the depth it was gripped at
    assert release.pose is not None and release.pose.position_m[2] == pytest.approx(cfg.place_gap_m + me.height_m - depth, abs=1e-9)


def test_a_hemmed_block_is_named_as_the_plan_names_it() -> None:
    from plantorv.errors import ExecutionError
    from plantorv.execution.placement import choose_grasp
    from plantorv.execution.targets import Belief
    from plantorv.model.symbolic import SymbolicState

    me = _wedged(0.04)
    belief = Belief({"b": me, "tray": TRAY}, {"b_sym": "b", "t_sym": "tray"}, SymbolicState(objects=()))
    with pytest.raises(ExecutionError, match=r"no clear grasp for 'b_sym': .*the wall of tray t_sym \(tray\)"):
        choose_grasp(belief, "b_sym", me.top_m[2] - grasp_depth(me))
