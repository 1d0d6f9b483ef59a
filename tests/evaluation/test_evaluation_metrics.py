"""Metric functions against small hand-computed cases."""

from __future__ import annotations

import math

import pytest

from plantorv.evaluation.matching import Prediction, match_frame
from plantorv.evaluation.metrics import aggregate, error_stats
from plantorv.evaluation.reference import FrameReference, ReferenceObject
from plantorv.evaluation.tags import TagRules
from plantorv.model.scene import ImageSize

RULES = TagRules()


def ref(*objs: tuple[str, float, float, float | None], frame: int = 1) -> FrameReference:
    return FrameReference(
        frame_id=frame,
        kind="ground-truth",
        image_size=ImageSize(width=640, height=480),
        objects=tuple(ReferenceObject(name=n, ref_px=(u, v), depth_mm=d) for n, u, v, d in objs),
    )


def pred(i: str, tag: str, u: float, v: float, depth: float | None = None, **kw: object) -> Prediction:
    return Prediction(id=i, tag=tag, center_px=(u, v), depth_mm=depth, **kw)  # type: ignore[arg-type]


def test_evaluation_tag_normalisation_aliases_and_ignored():
    assert RULES.normalize("  White and red  box ") == "white and red box"
    assert RULES.normalize("Partial robotic arm") == "robot base"
    assert RULES.is_ignored("Unknown Object") and not RULES.is_ignored("unknown")
    assert not RULES.counts_for_localization("Robot base")
    custom = TagRules(aliases={"Red Cube": "red block"}, ignored=["nothing"])
    assert custom.normalize("red cube") == "red block" and custom.is_ignored("NOTHING")


def test_evaluation_paper_matching_counts_duplicates_and_extras():
    r = ref(("Red block", 100, 100, 500.0), ("Blue block", 300, 100, 600.0), ("Green cup", 500, 300, 700.0))
    preds = [
        pred("a", "red block", 103, 104, 510.0),  # 5 px, +10 mm
        pred("b", "Red Block", 100, 112, 480.0),  # duplicate: 12 px, -20 mm (counts in the paper)
        pred("c", "blue block", 300, 100, None),  # 0 px, no depth
        pred("d", "yellow block", 10, 10, 400.0),  # extra
        pred("e", "Unknown object", 0, 0, 400.0),  # ignored
    ]
    m = match_frame(1, preds, r, RULES, "paper")
    assert m.recall == pytest.approx(2 / 3)
    assert m.precision == pytest.approx(2 / 3)  # {red, blue} of {red, blue, yellow}
    assert m.missed == {"green cup"} and m.extra == {"yellow block"}
    statuses = sorted((row.pred_id or "-", row.status) for row in m.rows)
    assert statuses == [("-", "missed"), ("a", "matched"), ("b", "matched"), ("c", "matched"),
                        ("d", "extra"), ("e", "ignored")]
    run = aggregate([m], [match_frame(1, preds, r, RULES, "one-to-one")])
    pos = run.paper.position_px
    assert pos is not None and pos.n == 3
    assert pos.median == pytest.approx(5.0)
    assert pos.rmse == pytest.approx(math.sqrt((25 + 144 + 0) / 3))
    depth = run.paper.depth_mm
    assert depth is not None and depth.n == 2  # the prediction without a depth is left out
    assert depth.median == pytest.approx(15.0) and depth.rmse == pytest.approx(math.sqrt((100 + 400) / 2))
    assert run.paper.depth_coverage == pytest.approx(2 / 3)


def test_evaluation_one_to_one_assigns_nearest_and_flags_duplicates():
    r = ref(("red block", 100, 100, 500.0), ("red block", 200, 100, 520.0), ("blue block", 300, 300, None))
    preds = [
        pred("a", "red block", 195, 100, 515.0),  # nearest to the second red block (5 px)
        pred("b", "red block", 110, 100, 505.0),  # nearest to the first (10 px)
        pred("c", "red block", 150, 100, 505.0),  # third red: a duplicate under 1:1
        pred("d", "blue block", 300, 310, 900.0),  # reference has no depth → no depth error
    ]
    one = match_frame(1, preds, r, RULES, "one-to-one")
    pairs = {row.pred_id: row for row in one.rows if row.status == "matched"}
    assert pairs["a"].ref_px == (200, 100) and pairs["a"].position_error_px == pytest.approx(5.0)
    assert pairs["b"].ref_px == (100, 100) and pairs["b"].position_error_px == pytest.approx(10.0)
    assert [row.pred_id for row in one.rows if row.status == "duplicate"] == ["c"]
    assert pairs["d"].depth_error_mm is None
    paper = match_frame(1, preds, r, RULES, "paper")
    run = aggregate([paper], [one])
    assert run.recall == 1.0  # set recall: both names found
    assert run.recall_1to1 == pytest.approx(3 / 3)
    assert run.precision_1to1 == pytest.approx(3 / 4)
    assert run.one_to_one.duplicates == 1 and run.paper.duplicates == 0
    assert run.paper.position_px is not None and run.paper.position_px.n == 4  # c counts in the paper (50 px)
    assert run.paper.position_px.max == pytest.approx(50.0)


def test_evaluation_recall_is_macro_over_scenes_and_empty_reference_scores_zero():
    r1 = ref(("a", 0, 0, None), ("b", 10, 10, None), frame=1)
    r2 = ref(("a", 0, 0, None), ("b", 10, 10, None), ("c", 20, 20, None), ("d", 30, 30, None), frame=2)
    r3 = ref(frame=3)
    frames = [
        (1, [pred("x", "a", 0, 0), pred("y", "b", 10, 10)], r1),  # 1.0
        (2, [pred("x", "a", 0, 0)], r2),  # 0.25
        (3, [pred("x", "a", 0, 0)], r3),  # no reference objects: 0, as in the paper
    ]
    paper = [match_frame(i, p, r, RULES, "paper") for i, p, r in frames]
    one = [match_frame(i, p, r, RULES, "one-to-one") for i, p, r in frames]
    run = aggregate(paper, one)
    assert run.frames == 3
    assert run.recall == pytest.approx((1.0 + 0.25 + 0.0) / 3)
    assert run.recall_1to1 == pytest.approx(3 / 6)  # micro: 3 of 6 references


def test_evaluation_robot_base_counts_for_recall_not_position():
    r = ref(("robot base", 10, 10, 900.0), ("cup", 100, 100, 500.0))
    preds = [pred("a", "Full robotic arm", 300, 300, 880.0), pred("b", "cup", 100, 103, 500.0)]
    m = match_frame(1, preds, r, RULES, "paper")
    assert m.recall == 1.0
    run = aggregate([m], [match_frame(1, preds, r, RULES, "one-to-one")])
    assert run.paper.position_px is not None and run.paper.position_px.n == 1
    assert run.paper.position_px.median == pytest.approx(3.0)
    assert run.paper.depth_mm is not None and run.paper.depth_mm.n == 2  # depth keeps the base


def test_evaluation_grasp_errors_use_reference_pixel_and_depth():
    r = ref(("cup", 100, 100, 500.0))
    p = pred("a", "cup", 120, 100, 530.0, grasp_px=(103.0, 96.0), grasp_depth_mm=498.0)
    m = match_frame(1, [p], r, RULES, "one-to-one")
    row = m.rows[0]
    assert row.grasp_error_px == pytest.approx(5.0) and row.grasp_depth_error_mm == pytest.approx(-2.0)
    run = aggregate([match_frame(1, [p], r, RULES, "paper")], [m])
    assert run.one_to_one.grasp_px is not None and run.one_to_one.grasp_px.median == pytest.approx(5.0)
    assert run.one_to_one.grasp_depth_mm is not None and run.one_to_one.grasp_depth_mm.rmse == pytest.approx(2.0)


def test_evaluation_error_stats_shares_and_variance():
    s = error_stats([10.0, 30.0, 60.0, float("nan")])
    assert s is not None and s.n == 3
    assert s.under_25 == pytest.approx(1 / 3) and s.under_50 == pytest.approx(2 / 3)
    assert s.var == pytest.approx(((10 - 100 / 3) ** 2 + (30 - 100 / 3) ** 2 + (60 - 100 / 3) ** 2) / 2)
    assert error_stats([]) is None
    single = error_stats([-4.0])
    assert single is not None and single.var is None and single.median == 4.0


def test_evaluation_metric_position_error_deprojects_both_points():
    from plantorv.model.camera import CameraIntrinsics

    cam = CameraIntrinsics(width=640, height=480, fx=600.0, fy=600.0, cx=320.0, cy=240.0)
    r = ref(("cup", 380, 240, 1000.0), ("robot base", 10, 10, 900.0))
    preds = [pred("a", "cup", 320, 240, 1000.0), pred("b", "robotic arm", 10, 10, 900.0), pred("c", "cup", 380, 240, None)]
    m = match_frame(1, preds, r, RULES, "paper", cam)
    by_id = {row.pred_id: row for row in m.rows}
    assert by_id["a"].position_error_mm == pytest.approx(100.0)  # 60 px at f=600 and 1 m
    assert by_id["b"].position_error_mm is None  # not localised
    assert by_id["c"].position_error_mm is None  # no depth
    run = aggregate([m], [match_frame(1, preds, r, RULES, "one-to-one", cam)])
    assert run.paper.position_mm is not None and run.paper.position_mm.n == 1
