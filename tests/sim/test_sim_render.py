"""Renderer against analytic geometry: plane depth, box top face pixel, depth/colour camera consistency."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.errors import SimError
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform
from plantorv.sim import geometry as g
from plantorv.sim.groundtruth import ground_truth
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import default_rig
from plantorv.sim.scenes import demo_world
from plantorv.sim.world import World

DOWN = Transform(rotation=((0, 1, 0), (1, 0, 0), (0, 0, -1)), translation_m=(0.3, 0.0, 0.9))  # looks straight down


def pinhole_rig() -> RGBDRig:
    color = CameraIntrinsics(width=80, height=60, fx=70.0, fy=70.0, cx=39.5, cy=29.5)
    depth = CameraIntrinsics(width=64, height=48, fx=50.0, fy=50.0, cx=31.5, cy=23.5)
    return RGBDRig(name="pin", color=color, depth=depth, T_color_depth=Transform(translation_m=(0.03, 0.0, 0.0)), T_base_camera=DOWN)


NOISELESS = RenderSettings.noiseless(robot_base=False, aruco=False)


def test_table_plane_renders_to_its_distance() -> None:
    r = render(World(), pinhole_rig(), NOISELESS)
    assert np.all(r.depth == 900)  # every depth pixel sees the table 0.9 m below
    assert np.allclose(r.depth_true_m, 0.9, atol=1e-9)
    assert np.all(r.color_hits.owner == g.OWNER_TABLE)


def test_box_top_face_lands_at_projected_pixel() -> None:
    rig = pinhole_rig()
    w = World()
    w.add(SimObject(id="b", name="red block", kind="block", color="red", rgb=PALETTE["red"], size_m=(0.05, 0.05, 0.05)), 0.32, 0.04, 0.3)
    r = render(w, rig, NOISELESS)
    gt = ground_truth(w, rig, r, NOISELESS)
    ob = gt.object("b")
    # The top centre (0.32, 0.04, 0.05) seen from (0.3, 0, 0.9) straight down: u = cx + f*dy/z, v = cy + f*dx/z.
    assert ob.top_center_px == pytest.approx((39.5 + 70 * 0.04 / 0.85, 29.5 + 70 * 0.02 / 0.85))
    assert ob.top_depth_mm == pytest.approx(850.0)
    u, v = (round(x) for x in ob.top_center_px)  # type: ignore[union-attr]
    assert r.color_hits.owner[v, u] == 0 and ob.top_center_visible
    assert r.color_hits.t[v, u] == pytest.approx(0.85)
    # Depth camera is 3 cm along colour x (= base y): the same top face is 0.85 m away there too.
    dz = r.depth_true_m
    ud = 31.5 + 50 * (0.04 - 0.03) / 0.85
    vd = 23.5 + 50 * 0.02 / 0.85
    assert dz[round(vd), round(ud)] == pytest.approx(0.85)
    assert r.depth[round(vd), round(ud)] == 850
    # Mask area ≈ the top face's projected area (side faces are edge-on from straight above).
    assert ob.visible_px == pytest.approx((70 * 0.05 / 0.85) ** 2, rel=0.25)


def test_femto_depth_and_colour_cameras_agree() -> None:
    """Deproject the depth image with the depth intrinsics and the extrinsic: table points lie at z = 0 and
    object points project into the colour image on the same object."""
    rig = default_rig(scale=0.25)
    w = demo_world("trays")
    r = render(w, rig, NOISELESS)
    assert rig.depth is not None and rig.T_base_camera is not None
    dcam = rig.depth
    uv = dcam.pixel_grid()
    z = r.depth_true_m.ravel()
    owner = r.depth_hits.owner.ravel()
    ok = np.isfinite(z) & np.isfinite(dcam.pixel_to_normalized(uv)).all(axis=1)
    p_depth = dcam.deproject(uv[ok], z[ok])
    p_base = r.t_base_depth.apply(p_depth)
    table = owner[ok] == g.OWNER_TABLE
    assert table.sum() > 1000
    assert np.abs(p_base[table, 2]).max() < 1e-6
    p_color = rig.extrinsic.apply(p_depth)
    uvc = rig.color.project(p_color)
    inside = (uvc[:, 0] > 0) & (uvc[:, 0] < rig.color.width - 1) & (uvc[:, 1] > 0) & (uvc[:, 1] < rig.color.height - 1)
    obj = (owner[ok] >= 0) & inside
    cu, cv = np.rint(uvc[obj, 0]).astype(int), np.rint(uvc[obj, 1]).astype(int)
    same = r.color_hits.owner[cv, cu] == owner[ok][obj]
    assert obj.sum() > 200 and same.mean() > 0.9  # the rest are pixels seen by one camera but occluded for the other
    # The depth camera really is another view: its image is not the colour image resized.
    assert r.depth.shape == (dcam.height, dcam.width) != rig.color.size[::-1]
    # Registering the depth image into the colour camera reproduces the colour camera's own exact depth.
    reg = np.full(rig.color.size[::-1], np.inf)
    ok_px = inside & np.isfinite(uvc).all(axis=1)
    cu, cv = np.rint(uvc[ok_px, 0]).astype(int), np.rint(uvc[ok_px, 1]).astype(int)
    np.minimum.at(reg, (cv, cu), p_color[ok_px, 2])
    truth = r.color_depth_true_m
    both = np.isfinite(reg) & np.isfinite(truth) & (r.color_hits.owner == g.OWNER_TABLE)
    assert both.sum() > 1000 and np.median(np.abs(reg[both] - truth[both])) < 0.002
    # Stored depth equals the analytic depth within rounding.
    valid = r.depth > 0
    assert np.abs(r.depth[valid] / 1000.0 - r.depth_true_m[valid]).max() <= 0.0005 + 1e-9


def test_colour_shading_varies_with_face_orientation() -> None:
    rig = default_rig(scale=0.25)
    r = render(demo_world("colors"), rig, NOISELESS)
    owner = r.color_hits.owner
    nz = r.color_hits.normal[..., 2]
    for k in range(len(demo_world("colors"))):
        top = r.rgb[(owner == k) & (nz > 0.9)].astype(float).mean(axis=0)
        side = r.rgb[(owner == k) & (np.abs(nz) < 0.1)].astype(float).mean(axis=0)
        assert top.sum() > side.sum() + 20
    table = r.rgb[owner == g.OWNER_TABLE].astype(float)
    assert table.std(axis=0).max() > 2  # the table has texture


def test_held_objects_vanish_and_moves_show() -> None:
    rig = default_rig(scale=0.25)
    w = demo_world("trays")
    before = render(w, rig, NOISELESS)
    idx = [o.id for o in w.placed].index("red_block")
    assert (before.color_hits.owner == idx).sum() > 20
    w.move("red_block", 0.38, 0.0)  # into the blue tray
    after = render(w, rig, NOISELESS)
    gt = ground_truth(w, rig, after, NOISELESS)
    assert gt.object("red_block").support == "blue_tray"
    assert not np.array_equal(before.rgb, after.rgb)
    w.hold("red_block")
    held = ground_truth(w, rig, render(w, rig, NOISELESS), NOISELESS)
    assert held.object("red_block").held and held.object("red_block").visible_px == 0


def test_rig_without_camera_pose_is_refused() -> None:
    with pytest.raises(SimError, match="T_base_camera"):
        render(World(), pinhole_rig().with_base(None), NOISELESS)


def test_shadows_fall_away_from_the_light() -> None:
    from plantorv.sim.render import LIGHT_DIR
    from plantorv.sim.shadows import shadowed

    w = World()
    w.add(SimObject(id="b", name="red block", kind="block", color="red", rgb=PALETTE["red"], size_m=(0.05, 0.05, 0.05)), 0.3, 0.0)
    w.add(SimObject(id="c", name="white cup", kind="cylinder", color="white", rgb=PALETTE["white"], size_m=(0.07, 0.07, 0.09)), 0.3, 0.2)
    prims = g.build_primitives(w, robot_base=False)
    up = np.array([[0.0, 0.0, 1.0]] * 4)
    behind_box = np.array([0.3, 0.0, 0.025]) - LIGHT_DIR * (0.025 / LIGHT_DIR[2])
    behind_cup = np.array([0.3, 0.2, 0.045]) - LIGHT_DIR * (0.045 / LIGHT_DIR[2])
    lit_box = np.array([0.3, 0.0, 0.0]) + 0.06 * np.array([LIGHT_DIR[0], LIGHT_DIR[1], 0.0]) / np.hypot(*LIGHT_DIR[:2])
    pts = np.array([behind_box, behind_cup, lit_box, [0.3, 0.0, 0.05]])  # last: the box's own top face
    assert shadowed(pts, up, prims, LIGHT_DIR).tolist() == [True, True, False, False]
    rig = default_rig(scale=0.25)
    on = render(w, rig, RenderSettings.noiseless(aruco=False, antialias=False))
    off = render(w, rig, RenderSettings.noiseless(aruco=False, shadows=False, antialias=False))
    darker = on.rgb.astype(int).sum(axis=2) < off.rgb.astype(int).sum(axis=2)
    assert darker.sum() > 20 and not (on.rgb.astype(int).sum(axis=2) > off.rgb.astype(int).sum(axis=2)).any()
    assert np.array_equal(on.depth, off.depth)


def test_antialiasing_blends_only_edge_pixels() -> None:
    rig = default_rig(scale=0.25)
    w = demo_world("colors")
    crisp = render(w, rig, RenderSettings.noiseless(aruco=False, antialias=False))
    smooth = render(w, rig, RenderSettings.noiseless(aruco=False))
    changed = np.any(crisp.rgb != smooth.rgb, axis=2)
    assert 0 < changed.mean() < 0.05
    from plantorv.sim.antialias import edge_pixels
    from plantorv.sim.render import shadow_map

    assert rig.T_base_camera is not None
    shadow = shadow_map(crisp.color_hits, g.build_primitives(w), rig.color, rig.T_base_camera)
    assert not (changed & ~edge_pixels(crisp.color_hits, shadow)).any()  # only edge pixels are resampled
    own = crisp.color_hits.owner
    # At an object's outline the anti-aliased colour lies between the object's and the table's.
    k = [o.id for o in w.placed].index("red_block")
    obj = own == k
    rim = obj & ~np.roll(obj, 1, axis=1)  # left outline pixels of the block
    inside = crisp.rgb[obj & np.roll(obj, 1, axis=1) & np.roll(obj, -1, axis=1)].astype(float).mean(axis=0)
    rim_px = smooth.rgb[rim].astype(float)
    assert rim_px.size and np.any(np.abs(rim_px - inside).sum(axis=1) > 30)
    assert np.array_equal(crisp.depth, smooth.depth) and np.array_equal(crisp.color_hits.owner, smooth.color_hits.owner)
