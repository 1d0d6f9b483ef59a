"""The parts behind real-tabletop perception: thin objects, outlines from colour, the robot keep-out, the
floating rule, bottleneck cuts, overlays whose labels do not collide."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plantorv.geometry.ur3 import joint_frames
from plantorv.model.mask import RLEMask
from plantorv.model.scene import ImageSize, Scene, SceneObject
from plantorv.perception.keepout import KeepOut, keepout_pixels
from plantorv.perception.overlay import draw_overlay_with_labels
from plantorv.perception.pipeline import perceive
from plantorv.perception.refine import refine_masks
from plantorv.perception.segmenters.geometric_reconcile import PieceStats, reconcile
from plantorv.perception.support import off_table_share, unsupported
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.world import World
from tests.perception.perception_simworld import perceive_world
from tests.perception.perception_tabletop_synth import Box, render, rig_vga, table

HOME = (math.pi, -1.7, 1.7, -1.5708, -1.5708, 0.0)


def _thin_world() -> World:
    w = World(name="thin")
    w.add(SimObject(id="marker", name="blue box", kind="box", color="blue", rgb=PALETTE["blue"],
                    size_m=(0.13, 0.016, 0.012), x=0, y=0), 0.30, 0.05, 0.4)
    w.add(SimObject(id="pen", name="red box", kind="box", color="red", rgb=PALETTE["red"],
                    size_m=(0.14, 0.01, 0.009), x=0, y=0), 0.28, -0.1, -0.3)
    w.add(SimObject(id="blk", name="green block", kind="block", color="green", rgb=PALETTE["green"],
                    size_m=(0.04, 0.04, 0.04), x=0, y=0), 0.35, -0.25, 0.0)
    return w


@pytest.mark.parametrize("scale", [0.5, 1.0])
def test_thin_objects_lying_on_the_table_are_found(scale: float) -> None:
    # A 9 mm pen and a 12 mm marker stand out of the table by less than the candidates' height: before,
    # the pen was never found and the marker only at full resolution.
    sc, scene = perceive_world(_thin_world(), scale, seed=1)
    found = {m.gt_id: m.iou for m in sc.matches if m.pred_id is not None}
    assert set(found) == {"marker", "pen", "blk"}, found
    assert min(found.values()) > 0.7
    assert len(scene.objects) == 3


def test_a_shadow_or_a_stain_is_no_thin_object() -> None:
    # Flat dark patches on the table (no rise): colour contrast alone is not an object.
    frame, _ = render(table() + [Box((0.35, 0.05, 0.0), (0.06, 0.06, 0.05), (0.1, 0.3, 0.8), instance=1)], rig_vga())
    rgb = frame.rgb.copy()
    rgb[300:330, 200:300] = (30, 30, 30)  # a stain on the table, at table height
    rgb[360:370, 380:520] = (20, 60, 200)  # a blue stripe printed on the table
    scene = perceive(frame.model_copy(update={"rgb": rgb}))
    assert len(scene.objects) == 1


def test_outlines_are_filled_and_trimmed_from_colour() -> None:
    # A white bowl on a brown table: depth found its rim; its floor (at table height) and no table pixel
    # belong to it; the table pixels the stereo smear added to the rim's outside edge leave it.
    h, w = 480, 640
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[:] = (140, 90, 60)
    yy, xx = np.mgrid[0:h, 0:w]
    r = np.hypot(yy - 240, xx - 320)
    bowl = r < 150
    rgb[bowl] = (235, 235, 230)
    rim = (r < 150) & (r > 115)
    smear = (r >= 150) & (r < 154)  # table pixels the depth said were bowl (the trim band: 4 px at VGA)
    table_px = ~bowl & ~smear
    (out,) = refine_masks([rim | smear], rgb, table_px)
    assert out[bowl].mean() > 0.97  # the floor is filled
    assert out[smear].mean() < 0.1  # the smear is trimmed
    assert not out[r > 155].any()


def test_reconcile_cuts_two_objects_joined_through_a_bottleneck() -> None:
    # Pieces 1 and 3 (uniform, different colours) share a surface segment only through piece 2, which
    # touches each along a short stretch: smeared depth bridging two objects.
    pieces = np.zeros((40, 90), np.int32)
    pieces[5:35, 5:40] = 1
    pieces[18:22, 40:50] = 2
    pieces[5:35, 50:85] = 3
    segments = (pieces > 0).astype(np.int32)
    n = 4
    st = PieceStats(uniform=np.array([False, True, False, True]), area=np.bincount(pieces.ravel(), minlength=n),
                    color=np.array([[0, 0, 1], [0.6, 0.3, 0.5], [0.4, 0.4, 0.5], [0.1, 0.3, 0.5]], np.float32),
                    low=np.full(n, 0.01), high=np.full(n, 0.05), up=np.zeros(n))
    out = reconcile(pieces, segments, st, np.zeros(2, bool), np.full(pieces.shape, 0.8, np.float32),
                    same_color=0.09)
    assert out[20, 20] != out[20, 70]
    # A wide contact is one surface: the same two pieces side by side along their whole height merge.
    wide = np.zeros_like(pieces)
    wide[5:35, 5:40] = 1
    wide[5:35, 40:75] = 3
    st2 = PieceStats(uniform=np.array([False, True, False, True]), area=np.bincount(wide.ravel(), minlength=n),
                     color=st.color, low=st.low, high=st.high, up=st.up)
    out2 = reconcile(wide, (wide > 0).astype(np.int32), st2, np.zeros(2, bool), np.full(wide.shape, 0.8, np.float32),
                     same_color=0.09)
    assert out2[20, 20] == out2[20, 60]


def test_floating_masks_are_unsupported_unless_they_touch_a_grounded_one() -> None:
    h = np.zeros((60, 60), np.float32)
    ground, lamp, on_top = np.zeros((3, 60, 60), bool)
    ground[40:55, 10:25] = True
    h[40:55, 10:25] = np.linspace(0.0, 0.05, 15)[:, None]
    lamp[5:15, 40:55] = True
    h[5:15, 40:55] = 0.30
    on_top[25:40, 10:25] = True  # rests on ``ground`` (touching it in the image)
    h[25:40, 10:25] = 0.09
    bad = unsupported([ground, lamp, on_top], h, 0.06)
    assert [i for i, _ in bad] == [1] and bad[0][1] == pytest.approx(0.30)
    over = np.ones_like(ground)
    over[:, 45:] = False
    assert off_table_share(lamp, over, h) == pytest.approx(2 / 3)


def _to_camera(points_base: np.ndarray, rig: object) -> np.ndarray:
    t = rig.T_base_camera  # type: ignore[attr-defined]
    return ((points_base - np.asarray(t.translation_m)) @ np.asarray(t.rotation)).astype(np.float32)


def test_the_keep_out_covers_the_arm_and_its_base_and_nothing_else() -> None:
    rig = rig_vga()
    frames = joint_frames(HOME)
    origins = np.array([f[:3, 3] for f in frames])
    on_arm = (origins[1:] + origins[:-1]) / 2  # the middle of every link
    base = np.array([[0.03, 0.0, 0.10]])
    away = np.array([[0.35, 0.2, 0.02], [0.5, -0.2, 0.05]])
    pts = _to_camera(np.concatenate([on_arm, base, away]), rig)[None]
    got = keepout_pixels(pts, rig.T_base_camera, KeepOut(joints_rad=HOME))
    assert got is not None
    assert got[0, : len(on_arm) + 1].all() and not got[0, len(on_arm) + 1:].any()
    base_only = keepout_pixels(pts, rig.T_base_camera, KeepOut())
    assert base_only is not None and base_only[0, len(on_arm)] and not base_only[0, 3: len(on_arm)].any()
    assert keepout_pixels(pts, None, KeepOut(joints_rad=HOME)) is None  # no T_base_camera: nothing known
    with pytest.raises(ValueError, match="6 joint angles"):
        KeepOut(joints_rad=(0.0, 1.0))


def test_the_arm_reaching_into_the_scene_is_no_object() -> None:
    from plantorv.execution.kinematics import inverse
    from plantorv.execution.motion import ROBOTIQ_2F85_TCP_OFFSET_M

    # A grey "gripper" stands where the tool of an arm at joints q is (tool down, 8 cm over the table).
    target = np.eye(4)
    target[:3, :3] = np.diag([1.0, -1.0, -1.0])
    target[:3, 3] = [0.33, 0.12, 0.08]
    tool = np.eye(4)
    tool[2, 3] = ROBOTIQ_2F85_TCP_OFFSET_M
    q = inverse(target, HOME, tool)
    assert q is not None
    boxes = table() + [Box((0.33, 0.12, 0.0), (0.04, 0.05, 0.12), (0.3, 0.3, 0.3), instance=9),
                       Box((0.35, -0.2, 0.0), (0.05, 0.05, 0.05), (0.8, 0.1, 0.1), instance=1)]
    frame, _ = render(boxes, rig_vga())
    seen = perceive(frame)
    kept = perceive(frame, keepout=KeepOut(joints_rad=tuple(float(v) for v in q)))
    assert len(seen.objects) == 2 and len(kept.objects) == 1
    assert kept.objects[0].tag.lower().startswith("red")


def test_overlay_labels_never_overlap() -> None:
    h, w = 240, 320
    objs = []
    for i in range(12):  # a crowded row of small objects, labels fighting for the same places
        x, y = 20 + 23 * i, 110 + (i % 2) * 8
        m = np.zeros((h, w), bool)
        m[y:y + 18, x:x + 18] = True
        objs.append(SceneObject(id=f"obj_{i + 1}", tag="Red block", bbox=(x, y, 18, 18), centroid_px=(x + 9, y + 9),
                                depth_mm=800.0, grasp_px=(x + 9, y + 9), mask=RLEMask.encode(m)))
    scene = Scene(image_size=ImageSize(width=w, height=h), objects=tuple(objs))
    img, rects = draw_overlay_with_labels(np.full((h, w, 3), 120, np.uint8), scene)
    assert img.shape == (h, w, 3) and len(rects) == len(objs)
    for i, a in enumerate(rects):
        assert a[0] >= 0 and a[1] >= 0 and a[0] + a[2] <= w and a[1] + a[3] <= h
        for b in rects[i + 1:]:
            assert (a[0] + a[2] <= b[0] or b[0] + b[2] <= a[0] or a[1] + a[3] <= b[1] or b[1] + b[3] <= a[1]), (a, b)
