"""Rendered sim scenes through the embedded pipeline: the robot base is not an object, blocks sorted into
trays of their colour are found one by one, rim pieces cut off by an occluder stay with their tray,
half-resolution frames keep every tray, and every object carries its footprint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plantorv.evaluation.simscore import Score, score
from plantorv.model.frame import RGBDFrame
from plantorv.model.scene import Scene
from plantorv.perception.filters import FilterConfig
from plantorv.perception.pipeline import perceive
from plantorv.perception.segmenters.geometric import GeometricSegmenter
from plantorv.sim.dataset import frame_seed
from plantorv.sim.groundtruth import ground_truth
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import default_rig
from plantorv.sim.scenes import demo_world, random_world
from plantorv.sim.world import World


def _run(world: World, scale: float, seed: int = 0, filters: FilterConfig | None = None) -> tuple[Scene, Score]:
    rig = default_rig(scale)
    settings = RenderSettings(seed=seed, aruco=False)
    res = render(world, rig, settings)
    truth = ground_truth(world, rig, res, settings)
    frame = RGBDFrame(rig=rig, rgb=res.rgb, depth=res.depth, name=world.name)
    scene = perceive(frame, labels=world.labels, filters=filters)
    return scene, score(scene, truth)


def _extras(scene: Scene, sc: Score) -> list[str]:
    used = {m.pred_id for m in sc.matches}
    return [f"{o.id} {o.tag} {o.position_base_m}" for o in scene.objects if o.id not in used]


def _sorted_colors(gap: float = 0.015, across: bool = False) -> World:
    """The ``colors`` demo after sorting: both blocks of a colour in the tray of that colour, ``gap`` apart."""
    w = demo_world("colors")
    trays = {o.color: o for o in w.objects if o.kind == "tray"}
    for color in ("blue", "red"):
        t = trays[color]
        c, s = math.cos(t.yaw), math.sin(t.yaw)
        blocks = [o for o in w.objects if o.kind == "block" and o.color == color]
        for sign, b in zip((1.0, -1.0), blocks, strict=True):
            d = sign * (b.size_m[0] + gap) / 2
            lx, ly = (0.0, d) if across else (d, 0.0)
            w.move(b.id, t.x + c * lx - s * ly, t.y + s * lx + c * ly, t.yaw)
    return w


def test_robot_base_is_not_an_object() -> None:
    world = demo_world("tower")
    scene, sc = _run(world, 0.5)
    assert sc.recall == 1.0 and not _extras(scene, sc), _extras(scene, sc)
    assert all(math.hypot(*o.position_base_m[:2]) > 0.12 for o in scene.objects if o.position_base_m)
    # Without the rule the grey base cylinder at the origin comes back as an object.
    cfg = FilterConfig(**{**_geometric_filters(), "robot_base_radius_m": None})
    scene2, sc2 = _run(world, 0.5, filters=cfg)
    assert any(o.position_base_m and math.hypot(*o.position_base_m[:2]) < 0.03 for o in scene2.objects)


def _geometric_filters() -> dict[str, object]:
    f = GeometricSegmenter.default_filters
    return {k: getattr(f, k) for k in f.__dataclass_fields__}


@pytest.mark.parametrize("across", [False, True])
def test_same_colour_blocks_sorted_into_trays_are_found_one_by_one(across: bool) -> None:
    scene, sc = _run(_sorted_colors(across=across), 1.0)
    assert sc.recall == 1.0 and sc.tag_accuracy == 1.0, [m for m in sc.matches if not m.tag_ok]
    assert not _extras(scene, sc)
    assert sorted(o.tag for o in scene.objects) == ["Blue block"] * 2 + ["Blue tray"] + ["Red block"] * 2 + ["Red tray"]


def test_rim_piece_cut_off_by_a_bottle_stays_with_its_tray() -> None:
    # random scene 12: a brown bottle hides the middle of the green tray's back wall.
    scene, sc = _run(random_world(1, 12), 1.0, seed=frame_seed(1, 12))
    assert sc.recall == 1.0
    assert not _extras(scene, sc), _extras(scene, sc)


def test_half_resolution_keeps_the_blue_tray_and_footprints_are_oriented() -> None:
    scene, sc = _run(demo_world("sort-trays"), 0.5)
    by_gt = {m.gt_id: m for m in sc.matches}
    assert by_gt["blue_tray"].pred_id is not None and by_gt["blue_tray"].tag_ok
    assert sc.tag_accuracy == 1.0, [m for m in sc.matches if not m.tag_ok]  # the tape's disc fill is ~0.845 here
    assert all(o.footprint_m is not None and o.footprint_m[0] >= o.footprint_m[1] for o in scene.objects)
    charger = scene.get(by_gt["black_charger"].pred_id or "")
    assert charger.footprint_m is not None and charger.size_m is not None
    # 10 x 5.5 cm turned 70 degrees: the axis-aligned box is wide, the footprint's short side is not.
    assert abs(charger.footprint_m[0] - 0.10) < 0.012 and abs(charger.footprint_m[1] - 0.055) < 0.01
    assert max(charger.size_m[:2]) > 0.08
    assert np.isfinite(charger.footprint_m).all()


def test_robot_rule_drops_base_masks_and_trims_others() -> None:
    from plantorv.perception.base import Segment
    from plantorv.perception.filters import apply_filters

    robot = np.zeros((100, 100), bool)
    robot[:, :10] = True
    base = np.zeros_like(robot)
    base[5:20, 2:12] = True  # 80 % on the robot base
    block = np.zeros_like(robot)
    block[5:20, 8:30] = True  # touches it with a few mixed pixels
    heights = np.full(robot.shape, 0.03, np.float32)
    cfg = FilterConfig(min_area_pct=None, max_area_pct=None, large_area_pct=None)
    kept, dropped = apply_filters([Segment(mask=base), Segment(mask=block)], cfg, heights, robot)
    assert [d.index for d in dropped] == [0] and "robot base" in dropped[0].reason
    (only,) = kept
    assert not (only.mask & robot).any() and int(only.mask.sum()) == 15 * 20


@pytest.mark.parametrize("name", ["sam-onnx", "concept-http"])
def test_network_segmenters_keep_small_blocks_at_1080p(name: str) -> None:
    from plantorv import registry
    from plantorv.perception.base import Segment
    from plantorv.perception.filters import apply_filters

    cfg = registry.load("segmenter", name).default_filters
    mask = np.zeros((1080, 1920), bool)
    mask[500:530, 900:935] = True  # a 3 cm block at ~1 m: 0.05 % of the image
    kept, _ = apply_filters([Segment(mask=mask)], cfg)
    assert len(kept) == 1
    speck = np.zeros_like(mask)
    speck[10:14, 10:14] = True
    assert apply_filters([Segment(mask=speck)], cfg)[0] == []


def test_half_resolution_sorted_trays_do_not_fail() -> None:
    # A tray label merged into another tray's rim group once made the rim-piece step index past the end.
    scene, sc = _run(_sorted_colors(across=True), 0.5)
    by_gt = {m.gt_id: m for m in sc.matches}
    assert by_gt["blue_tray"].tag_ok and by_gt["red_tray"].tag_ok


def test_lower_block_of_a_stack_is_not_a_cylinder() -> None:
    # random scene 5: a block on the green block hides most of its top face, whose hull then looks round;
    # with cup and bottle labels in the list (a dataset-wide label file) it used to become "green cup".
    world = random_world(1, 5)
    labels = [*world.labels, "green cup", "green bottle", "blue cup", "red cup"]
    rig = default_rig(1.0)
    settings = RenderSettings(seed=frame_seed(1, 5), aruco=False)
    res = render(world, rig, settings)
    truth = ground_truth(world, rig, res, settings)
    scene = perceive(RGBDFrame(rig=rig, rgb=res.rgb, depth=res.depth, name="r5"), labels=labels)
    sc = score(scene, truth)
    lower = next(m for m in sc.matches if m.gt_id == "green_block")
    assert lower.pred_id is not None and lower.tag_ok, scene.get(lower.pred_id or "").tag if lower.pred_id else None
    assert scene.get(lower.pred_id).attributes.shape == "block"


def test_scattered_pixels_are_not_an_object() -> None:
    import numpy as np

    from plantorv.perception.base import Segment
    from plantorv.perception.filters import FilterConfig, apply_filters

    block = np.zeros((200, 300), bool)
    block[50:90, 60:100] = True
    sliver = np.zeros((200, 300), bool)
    sliver[120:180:6, 20:280:5] = True  # a wide box of sparse pixels, like a shadow edge
    kept, dropped = apply_filters([Segment(block), Segment(sliver)], FilterConfig(min_area_pct=None, max_area_pct=None))
    assert len(kept) == 1 and kept[0].mask is block or np.array_equal(kept[0].mask, block)
    assert any("scattered" in d.reason for d in dropped)
    # off: the rule can be disabled
    kept, _ = apply_filters([Segment(block), Segment(sliver)],
                            FilterConfig(min_area_pct=None, max_area_pct=None, min_bbox_fill=None))
    assert len(kept) == 2


def test_footprint_yaw_is_measured_on_the_points() -> None:
    import math

    from plantorv.perception.pipeline import perceive
    from plantorv.sim.render import render
    from plantorv.sim.rig import default_rig
    from plantorv.sim.scenes import demo_world

    w = demo_world("sort-trays")
    rig = default_rig()
    scene = perceive(render(w, rig).frame(rig), labels=w.labels)
    charger = next(o for o in scene.objects if o.tag == "Black charger")
    assert charger.footprint_yaw_rad is not None
    err = (math.degrees(charger.footprint_yaw_rad) - 70.0 + 90.0) % 180.0 - 90.0
    assert abs(err) < 5.0
