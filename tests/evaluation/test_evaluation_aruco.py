"""ArUco reference extraction against marker images rendered at known poses."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.errors import ConfigError, ReferenceFileError
from plantorv.evaluation.aruco import extract_reference
from plantorv.evaluation.markers import load_marker_config, parse_marker_config
from plantorv.evaluation.reference import load_reference, save_reference
from tests.evaluation.conftest import PlacedMarker, facing_camera, render_markers, rot_x, rot_z


def _scene() -> list[PlacedMarker]:
    return [
        PlacedMarker(1, facing_camera(rot_x(25)), np.array([0.0, 0.10, 0.80])),  # world marker on the table
        PlacedMarker(4, facing_camera(rot_z(30)), np.array([-0.18, -0.05, 0.62])),
        PlacedMarker(13, facing_camera(rot_x(-35) @ rot_z(-15)), np.array([0.17, -0.08, 0.70])),
        PlacedMarker(2, facing_camera(), np.array([0.20, 0.17, 0.95])),  # robot base
    ]


def test_evaluation_reference_pixels_and_depths_match_known_poses(camera):
    markers = _scene()
    image = render_markers(camera, markers)
    config = load_marker_config("aruco-paper")
    ref = extract_reference(image, camera, config, frame_id=7, image_name="m.png")
    assert ref.frame_id == 7 and ref.kind == "aruco" and ref.world_marker_id == 1
    by_id = {o.marker_id: o for o in ref.objects}
    assert set(by_id) == {4, 13, 2}  # the paper counts the robot base as an object
    assert by_id[4].name == "Wide and large blue Lego block"
    assert by_id[2].name == "robot base"
    for m in markers[1:]:
        o = by_id[m.marker_id]
        u, v = m.tag_box_center(camera)
        assert abs(o.ref_px[0] - u) < 0.5 and abs(o.ref_px[1] - v) < 0.5, (o.ref_px, (u, v))
        centre = camera.project(m.t[None])[0]
        assert np.hypot(*(np.asarray(o.center_px) - centre)) < 0.5
        assert o.depth_mm == pytest.approx(m.depth_mm, rel=0.01)  # sub-pixel corners on 60–150 px markers
        assert o.reprojection_px is not None and o.reprojection_px < 0.5
    # world frame: the object pose in world equals inv(T_cw) T_ct
    world = markers[0]
    expected = world.R.T @ (markers[1].t - world.t)
    assert np.allclose(by_id[4].T_world_object.translation_m, expected, atol=0.004)
    assert ref.robot is not None and ref.robot.marker_id == 2


def test_evaluation_reference_json_round_trip_named_by_frame_id(tmp_path, camera):
    image = render_markers(camera, _scene())
    ref = extract_reference(image, camera, load_marker_config("aruco-paper"), frame_id=42)
    path = save_reference(ref, tmp_path)
    assert path.name == "ref_42.json"
    again = load_reference(path)
    assert again == ref


def test_evaluation_missing_world_marker_is_a_reference_error(camera):
    image = render_markers(camera, [PlacedMarker(4, facing_camera(), np.array([0.0, 0.0, 0.6]))])
    with pytest.raises(ReferenceFileError, match=r"no world marker \(id 1\).*markers seen: 4"):
        extract_reference(image, camera, load_marker_config("aruco-paper"), frame_id=1)


def test_evaluation_unknown_marker_id_is_noted_not_fatal(camera):
    markers = [
        PlacedMarker(1, facing_camera(), np.array([0.0, 0.1, 0.8])),
        PlacedMarker(77, facing_camera(), np.array([0.15, -0.05, 0.7])),
    ]
    ref = extract_reference(render_markers(camera, markers), camera, load_marker_config("aruco-paper"), frame_id=3)
    assert ref.objects == ()
    assert any("marker id 77 is not in the marker map" in n for n in ref.notes)


def test_evaluation_world_id_and_size_are_configurable(camera):
    cfg = parse_marker_config("world_id: 9\nmarker_side_m: 0.05\nobjects: {4: cube}\n")
    m = [PlacedMarker(9, facing_camera(), np.array([0.0, 0.1, 0.5]), side_m=0.05),
         PlacedMarker(4, facing_camera(), np.array([0.1, 0.0, 0.45]), side_m=0.05)]
    ref = extract_reference(render_markers(camera, m), camera, cfg, frame_id=1)
    assert [o.name for o in ref.objects] == ["cube"]
    assert ref.objects[0].depth_mm == pytest.approx(450.0, rel=0.01)
    assert ref.robot is None  # base id 2 absent


def test_evaluation_image_size_must_match_camera(camera):
    small = np.zeros((100, 100, 3), np.uint8)
    with pytest.raises(ReferenceFileError, match="marker image is 100x100 but the camera is 640x480"):
        extract_reference(small, camera, load_marker_config("aruco-paper"), frame_id=1)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("dictionary: DICT_9X9_1\n", "unknown ArUco dictionary"),
        ("marker_side_m: -1\n", "marker side must be a positive"),
        ("objects: {1: thing}\n", "marker id 1 is both a frame marker"),
        ("colour: red\n", "unknown key 'colour'"),
        ("[1, 2]\n", "expected a mapping"),
    ],
)
def test_evaluation_bad_marker_maps_are_one_line_config_errors(text, needle):
    with pytest.raises(ConfigError, match=needle):
        parse_marker_config(text, source="aruco.yaml")


def test_evaluation_paper_map_has_26_objects_plus_end_effector():
    cfg = load_marker_config("aruco-paper")
    assert cfg.dictionary == "DICT_6X6_250" and cfg.marker_side_m == 0.095
    assert (cfg.world_id, cfg.base_id) == (1, 2)
    assert sorted(cfg.objects) == list(range(4, 31))
    assert cfg.objects[30] == "End-effector with grappler"
