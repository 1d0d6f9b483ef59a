"""Plane fit, mask filters, colour naming, label scoring, depth association."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.errors import PerceptionError
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.perception.annotators.heuristic import MIN_SCORE, Properties, score_label
from plantorv.perception.base import FrameContext, Segment
from plantorv.perception.color import mask_color, name_lab, rgb_to_lab
from plantorv.perception.filters import FilterConfig, apply_filters
from plantorv.perception.grounding import bbox_center_depth, ground
from plantorv.perception.plane import fit_support_plane, heights


def test_plane_fit_with_outliers() -> None:
    rng = np.random.default_rng(1)
    n = np.array([0.1, -0.7, -0.7])
    n /= np.linalg.norm(n)
    a = rng.uniform(-0.4, 0.4, (20000, 2))
    e1 = np.cross(n, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    pts = -0.85 * n + a[:, :1] * e1 + a[:, 1:] * e2 + rng.normal(0, 0.001, (20000, 1)) * n
    junk = rng.uniform([-0.3, -0.3, 0.4], [0.3, 0.3, 0.9], (6000, 3))
    plane = fit_support_plane(np.concatenate([pts, junk]))
    got = np.array(plane.normal)
    assert np.degrees(np.arccos(abs(got @ n))) < 0.3
    assert plane.d > 0 and abs(plane.d - 0.85) < 0.002  # oriented towards the camera
    h = heights(pts.astype(np.float32), plane)
    assert abs(float(np.median(h))) < 1e-3


def test_plane_fit_refuses_scattered_points() -> None:
    rng = np.random.default_rng(2)
    with pytest.raises(PerceptionError, match="no dominant support plane"):
        fit_support_plane(rng.uniform(-1, 1, (5000, 3)) + [0, 0, 3])
    with pytest.raises(PerceptionError, match="too few"):
        fit_support_plane(np.full((10, 3), np.nan))


def _seg(h: int, w: int, box: tuple[int, int, int, int], score: float = 1.0) -> Segment:
    m = np.zeros((h, w), bool)
    y0, y1, x0, x1 = box
    m[y0:y1, x0:x1] = True
    return Segment(mask=m, score=score)


def test_filters_drop_with_reasons_and_keep_nested_objects() -> None:
    h, w = 100, 100
    segs = [
        _seg(h, w, (0, 50, 0, 50)),  # 25 %: background
        _seg(h, w, (10, 11, 10, 11)),  # 0.01 %: too small
        _seg(h, w, (60, 75, 60, 75)),  # 2.25 %: kept
        _seg(h, w, (60, 75, 60, 74), score=0.5),  # duplicate of the previous one, lower score
        _seg(h, w, (80, 98, 0, 40)),  # 7.2 %: tray-like container
        _seg(h, w, (85, 90, 10, 15)),  # inside the container: kept, carved out of it
    ]
    cfg = FilterConfig(min_area_pct=0.2, max_area_pct=8.0, large_area_pct=None)
    kept, dropped = apply_filters(segs, cfg)
    reasons = {d.index: d.reason for d in dropped}
    assert reasons[0].startswith("background")
    assert reasons[1].startswith("too small")
    assert reasons[3].startswith("duplicate of mask 2")
    assert len(kept) == 3
    container = kept[1].mask
    assert not container[85:90, 10:15].any() and container[80:98, 0:40].sum() == 18 * 40 - 25


def test_filters_paper_band_flags_robot_and_drops_support_plane() -> None:
    h, w = 100, 100
    big = _seg(h, w, (0, 35, 0, 35))  # 12.25 % > 10 %: robot candidate
    mid = _seg(h, w, (50, 70, 50, 90))  # 8 %: between 6.5 % and 10 %: dropped
    flat = _seg(h, w, (70, 75, 70, 80))
    heights_m = np.full((h, w), 0.05, np.float32)
    heights_m[70:75, 70:80] = 0.001
    kept, dropped = apply_filters([big, mid, flat], FilterConfig(), heights_m)
    assert [s.kind_hint for s in kept] == ["robot"]
    assert {d.index: d.reason.split(":")[0] for d in dropped} == {1: "too large", 2: "support plane"}


@pytest.mark.parametrize("name", ["red", "orange", "yellow", "green", "blue", "purple", "white", "black"])
def test_colour_naming_is_robust_to_shading(name: str) -> None:
    albedo = {"red": (0.8, 0.1, 0.1), "orange": (0.95, 0.45, 0.05), "yellow": (0.92, 0.82, 0.1),
              "green": (0.12, 0.6, 0.18), "blue": (0.1, 0.25, 0.8), "purple": (0.5, 0.15, 0.65),
              "white": (0.92, 0.92, 0.9), "black": (0.04, 0.04, 0.045)}[name]
    # A block: lit top, two shaded sides (shade 1.0, 0.65, 0.4), sRGB encoded.
    img = np.zeros((30, 30, 3), np.uint8)
    for rows, shade in ((slice(0, 10), 1.0), (slice(10, 20), 0.65), (slice(20, 30), 0.4)):
        lin = np.clip(np.array(albedo) * shade, 0, 1)
        srgb = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
        img[rows] = (srgb * 255 + 0.5).astype(np.uint8)
    got, conf, _ = mask_color(img, np.ones((30, 30), bool))
    assert got == name and conf > 0.3


def test_grey_is_neither_white_nor_black() -> None:
    assert name_lab(rgb_to_lab(np.array([[128, 128, 130]], np.uint8))[0])[0] == "grey"


def test_label_scoring_tells_apart_by_size_shape_and_noun() -> None:
    charger = Properties("black", 0.9, "box", "large", 0.10)
    adapter = Properties("black", 0.9, "block", "small", 0.045)
    labels = ["Black charger", "Black power adapter", "Blue tray", "Orange small box"]
    best = {p: max(labels, key=lambda lb, p=p: score_label(lb, p)) for p in (charger, adapter)}
    assert best[charger] == "Black charger" and best[adapter] == "Black power adapter"
    small_blue = Properties("blue", 0.9, "block", "small", 0.03)
    assert max(["Wide and large blue Lego block", "Small blue Lego block"], key=lambda lb: score_label(lb, small_blue)) \
        == "Small blue Lego block"
    assert score_label("Red tray", small_blue) < 0



def test_a_shaded_white_side_still_matches_a_white_label_unless_grey_is_listed() -> None:
    # The lower block of a stack shows only a shaded side: it reads grey.
    shaded = Properties("grey", 0.6, "block", "small", 0.05)
    labels = ["white block", "yellow block", "white bottle"]
    assert max(labels, key=lambda lb: score_label(lb, shaded)) == "white block"
    assert score_label("white block", shaded) >= MIN_SCORE
    assert max([*labels, "grey block"], key=lambda lb: score_label(lb, shaded)) == "grey block"
    assert score_label("yellow block", shaded) < 0  # a chromatic name is still a contradiction
    assert score_label("white block", Properties("black", 0.6, "block", "small", 0.05)) < 0  # not neighbours

def _ctx(depth: np.ndarray) -> FrameContext:
    h, w = depth.shape
    cam = CameraIntrinsics(width=w, height=h, fx=50.0, fy=50.0, cx=w / 2, cy=h / 2)
    frame = RGBDFrame(rig=RGBDRig(color=cam), rgb=np.zeros((h, w, 3), np.uint8), depth=np.nan_to_num(depth * 1000).astype(np.uint16))
    pts = np.dstack([depth, depth, depth]).astype(np.float32)
    return FrameContext(frame=frame, depth_m=depth.astype(np.float32), points_camera=pts)


def test_depth_association_median_mad_and_fallbacks() -> None:
    depth = np.full((20, 20), np.nan, np.float32)
    depth[2:8, 2:8] = 0.5
    depth[2:4, 2:8] = 0.6  # a third of the mask further away
    m1 = np.zeros((20, 20), bool)
    m1[2:8, 2:8] = True
    m2 = np.zeros((20, 20), bool)
    m2[12:16, 12:16] = True  # no valid depth under it at all
    depth[14, 13] = 0.7  # ... but a valid pixel in the bbox centre's 3x3 window
    m2[14, 13] = False
    g1, g2 = ground(_ctx(depth), [Segment(mask=m1), Segment(mask=m2)], "mask-median")
    assert g1.depth_method == "mask-median" and g1.depth_mm == pytest.approx(500.0)
    assert g1.depth_spread_mm == pytest.approx(0.0)
    assert g2.depth_method == "bbox-center-fallback" and g2.depth_mm == pytest.approx(700.0)
    (g3,) = ground(_ctx(depth), [Segment(mask=m1)], "bbox-center")
    assert g3.depth_method == "bbox-center" and g3.depth_mm == pytest.approx(500.0)
    spread = depth.copy()
    spread[2:8, 2:5] = 0.52
    (g4,) = ground(_ctx(spread), [Segment(mask=m1)], "mask-median")
    assert g4.depth_spread_mm == pytest.approx(10.0, abs=0.01)  # MAD of {500, 520, 600}-mix
    assert bbox_center_depth(np.full((5, 5), np.nan), (0, 0, 5, 5)) is None


def test_an_exact_colour_outweighs_the_block_box_threshold() -> None:
    """A grey box measured as a block (its sides near the block/box line) is the "Grey box", not the
    "Black block" of the neighbouring grey and its measured shape; the shape still decides between two
    labels of its colour."""
    labels = ["Grey box", "Black block", "Blue tray"]
    grey_block = Properties("grey", 0.8, "block", "large", 0.064)
    assert max(labels, key=lambda lb: score_label(lb, grey_block)) == "Grey box"
    black_block = Properties("black", 0.8, "block", "large", 0.06)
    assert max(labels, key=lambda lb: score_label(lb, black_block)) == "Black block"
    both = ["Grey box", "Grey block"]
    assert max(both, key=lambda lb: score_label(lb, grey_block)) == "Grey block"
    assert score_label("Grey box", grey_block) >= MIN_SCORE


def test_colour_names_hold_in_deep_shade_and_on_mostly_shaded_masks() -> None:
    """A brown block in a bottle's shadow (L* 10, C* 13) is brown, not black; a black one stays black;
    a mask whose median is grey but whose lit quarter shows a hue is named by that hue."""
    import numpy as np

    from plantorv.perception.color import mask_color, name_lab

    assert name_lab(np.array([10.3, 7.0, 11.3]))[0] == "brown"
    assert name_lab(np.array([12.0, 1.0, -1.5]))[0] == "black"
    assert name_lab(np.array([55.0, 2.0, 3.0]))[0] == "grey"
    # 70 % shaded purple side faces read grey-ish by the median; the lit 30 % is clearly purple
    lab = np.zeros((40, 40, 3), np.float32)
    lab[:28] = (30.0, 6.0, -6.0)
    lab[28:] = (55.0, 30.0, -30.0)
    mask = np.ones((40, 40), bool)
    assert name_lab(np.median(lab[mask], axis=0))[0] in ("grey", "black")
    assert mask_color(np.zeros((40, 40, 3), np.uint8), mask, lab)[0] == "purple"
