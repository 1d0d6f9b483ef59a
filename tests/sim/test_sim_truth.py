"""Ground truth: JSON round-trip, world rebuilt from it; ArUco render detectable by a plain detector."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.sim import geometry as g
from plantorv.sim.groundtruth import FrameTruth, ground_truth, load_truth
from plantorv.sim.markers import FIRST_OBJECT_MARKER_ID, marker_specs
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import default_rig
from plantorv.sim.scenes import demo_world, random_world
from plantorv.sim.world import World


def test_truth_json_round_trip_and_rebuilds_world(tmp_path: Path) -> None:
    rig = default_rig(scale=0.25)
    w = random_world(3, 1)
    s = RenderSettings(seed=2)
    r = render(w, rig, s)
    gt = ground_truth(w, rig, r, s, frame=1, source="sim:random:3:1")
    back = load_truth(gt.model_dump_json())
    assert back == gt
    p = tmp_path / "gt.json"
    p.write_text(gt.model_dump_json())
    assert World.load(p).to_dict() == w.to_dict()
    assert set(back.labels) == {o.name for o in w}
    for o in back.objects:
        assert o.visible_px == o.mask.area
        m = o.mask.decode()
        assert m.shape == (rig.color.height, rig.color.width)
        assert np.array_equal(m, r.color_hits.owner == [x.id for x in w.placed].index(o.id))
        assert o.box_extent_m[2] == pytest.approx(o.size_m[2])
        assert o.marker_id is not None and o.marker_id >= FIRST_OBJECT_MARKER_ID
    vis = [o for o in back.objects if o.top_center_visible]
    assert vis and all(o.top_center_px is not None and o.top_depth_mm is not None for o in vis)


def test_aruco_render_is_detected_by_plain_detector() -> None:
    rig = default_rig()  # the one full-resolution render of the suite
    w = demo_world("sort-trays")
    s = RenderSettings(seed=0)
    r = render(w, rig, s)
    gt: FrameTruth = ground_truth(w, rig, r, s)
    assert r.rgb_aruco is not None
    bgr = cv2.cvtColor(r.rgb_aruco, cv2.COLOR_RGB2BGR)
    det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_6X6_250), cv2.aruco.DetectorParameters())
    corners, ids, _ = det.detectMarkers(bgr)
    found = {int(i): c.reshape(4, 2) for i, c in zip(ids.ravel(), corners, strict=True)} if ids is not None else {}
    owner = r.color_hits.owner
    specs = {m.id: m for m in r.markers}
    expected = set()
    for m in gt.markers:
        assert m.corners_px is not None
        pts = np.rint(np.array(m.corners_px)).astype(int)
        if all(owner[v, u] == specs[m.id].owner for u, v in pts):
            expected.add(m.id)
    assert {1, 2} <= expected and len(expected) >= 6
    assert expected <= set(found), (expected, set(found))
    assert set(found) <= {m.id for m in gt.markers}  # no phantom ids
    for mid in expected:
        assert np.abs(found[mid] - np.array(gt.markers[[m.id for m in gt.markers].index(mid)].corners_px)).max() < 2.5  # integer corners: no refinement
    # Markers are only in the ArUco render; the plain photo has none.
    c2, ids2, _ = det.detectMarkers(cv2.cvtColor(r.rgb, cv2.COLOR_RGB2BGR))
    assert ids2 is None or len(ids2) == 0
    # The sticker stays inside the top face of every object.
    for spec in marker_specs(w):
        if spec.owner >= 0:
            o = w.placed[spec.owner]
            assert spec.sticker_m <= min(o.size_m[:2])
        else:
            assert spec.owner == g.OWNER_TABLE
