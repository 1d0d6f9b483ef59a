"""Rig files in three layouts, the femto-mega preset, images, scene files: loading and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.errors import InputError, RigError, SceneFileError
from plantorv.io.atomic import write_text_atomic
from plantorv.io.dataset import frame_paths, parse_frame_range
from plantorv.io.framefile import load_frame
from plantorv.io.images import read_depth, read_rgb, write_depth, write_rgb
from plantorv.io.rigfile import load_rig, parse_rig
from plantorv.io.scenefile import load_scene, save_scene
from plantorv.model import ImageSize, Scene

PLANTORV_RIG = """
name: bench
color: {width: 1280, height: 720, fx: 900.0, fy: 901.0, cx: 640.5, cy: 360.5,
        distortion_model: plumb_bob, distortion: [0.1, -0.05, 0.0, 0.0, 0.01]}
depth: {width: 640, height: 576, fx: 504.7, fy: 504.8, cx: 324.9, cy: 339.2, unit_m: 0.001,
        distortion_model: rational_polynomial, distortion: [1, 0.5, 0, 0, 0.01, 1.1, 0.6, 0.02]}
depth_to_color: {rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], translation_m: [-0.032, 0, 0.002]}
T_base_camera: {rotation: [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], translation_m: [0.3, 0.0, 0.9]}
x_extra_key_is_fine: true
"""

ROS_RIG = """
image_width: 640
image_height: 480
camera_name: wrist
camera_matrix: {rows: 3, cols: 3, data: [610.0, 0, 321.0, 0, 611.0, 239.0, 0, 0, 1]}
distortion_model: plumb_bob
distortion_coefficients: {rows: 1, cols: 5, data: [0.11, -0.2, 0.001, 0.0, 0.05]}
rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}
"""

OPENCV_RIG = """%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 600., 0., 320., 0., 601., 240., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.2, 0., 0., 0.03 ]
"""


def test_plantorv_layout(tmp_path: Path) -> None:
    p = tmp_path / "rig.yaml"
    p.write_text(PLANTORV_RIG)
    rig = load_rig(p)
    assert rig.name == "bench" and rig.color.width == 1280 and rig.depth is not None
    assert rig.depth.distortion_model == "rational_polynomial"
    assert rig.T_color_depth is not None and rig.T_color_depth.translation_m == (-0.032, 0.0, 0.002)
    assert rig.T_base_camera is not None
    assert np.allclose(rig.T_base_camera.apply(np.zeros(3)), [0.3, 0.0, 0.9])


def test_registered_rig_may_omit_depth() -> None:
    rig = parse_rig("color: {width: 64, height: 48, fx: 50, fy: 50, cx: 32, cy: 24}\n")
    assert rig.registered and rig.depth_camera == rig.color


def test_ros_camera_info_layout() -> None:
    rig = parse_rig(ROS_RIG)
    assert rig.name == "wrist" and rig.registered
    assert (rig.color.fx, rig.color.fy, rig.color.cx, rig.color.cy) == (610.0, 611.0, 321.0, 239.0)
    assert rig.color.distortion == (0.11, -0.2, 0.001, 0.0, 0.05)


def test_opencv_filestorage_layout() -> None:
    rig = parse_rig(OPENCV_RIG)
    assert rig.color.size == (640, 480) and rig.color.fy == 601.0
    assert rig.color.distortion_model == "plumb_bob" and rig.color.distortion[4] == pytest.approx(0.03)


def test_femto_mega_preset_is_fixed_and_orthonormal() -> None:
    rig = load_rig("femto-mega")
    assert rig.color.size == (1920, 1080) and rig.depth is not None and rig.depth.size == (640, 576)
    r = rig.extrinsic.R
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)
    # the slip was only in R[0][0]; the rest of the factory matrix is kept
    assert r[0, 0] == pytest.approx(0.99999, abs=1e-4) and r[1, 2] == pytest.approx(0.104173, abs=1e-5)
    assert rig.extrinsic.translation_m[0] == pytest.approx(-0.0326072)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("color: {width: 64, height: 48, fy: 50, cx: 32, cy: 24}", "color.fx: required field is missing"),
        ("color: {width: 64, height: 48, fx: -50, fy: 50, cx: 32, cy: 24}", "color.fx: focal length must be positive"),
        ("color: {width: abc, height: 48, fx: 50, fy: 50, cx: 32, cy: 24}", "color.width"),
        ("color: {width: 64, height: 48, fx: 50, fy: 50, cx: 32, cy: 24, distortion_model: fisheye}", "color.distortion_model"),
        (
            "color: {width: 64, height: 48, fx: 50, fy: 50, cx: 32, cy: 24}\n"
            "depth: {width: 64, height: 48, fx: 50, fy: 50, cx: 32, cy: 24}\n"
            "depth_to_color: {rotation: [[0.99, 0, 0], [0, 1, 0], [0, 0, 1]]}",
            "depth_to_color.rotation: rotation is not orthonormal",
        ),
        (
            "color: {width: 64, height: 48, fx: 50, fy: 50, cx: 32, cy: 24}\n"
            "depth: {width: 64, height: 48, fx: 50, fy: 50, cx: 32, cy: 24}",
            "depth_to_color: is missing",
        ),
        ("just a string", "expected a mapping"),
        ("color: [1, 2", "not valid YAML"),
        ("foo: 1", "unrecognised rig layout"),
        ("image_width: 640\ncamera_matrix: {data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}", "image size is missing"),
    ],
)
def test_bad_rig_files_name_file_and_field(tmp_path: Path, text: str, needle: str) -> None:
    p = tmp_path / "bad_rig.yaml"
    p.write_text(text)
    with pytest.raises(RigError) as info:
        load_rig(p)
    msg = info.value.one_line()
    assert str(p) in msg and needle in msg
    assert "\n" not in msg


def test_missing_rig_lists_presets(tmp_path: Path) -> None:
    with pytest.raises(RigError, match="presets: .*femto-mega"):
        load_rig("no-such-rig")


def test_images_round_trip_and_bad_images(tmp_path: Path) -> None:
    rgb = np.zeros((6, 8, 3), np.uint8)
    rgb[..., 0] = 200  # red channel in RGB order
    write_rgb(tmp_path / "c.png", rgb)
    assert np.array_equal(read_rgb(tmp_path / "c.png"), rgb)
    depth = (np.arange(48, dtype=np.uint16).reshape(6, 8) * 37)
    write_depth(tmp_path / "d.png", depth)
    assert np.array_equal(read_depth(tmp_path / "d.png"), depth)

    (tmp_path / "trunc.png").write_bytes((tmp_path / "c.png").read_bytes()[:40])
    (tmp_path / "text.png").write_text("not an image")
    cv2.imwrite(str(tmp_path / "d8.png"), np.zeros((6, 8), np.uint8))
    for name, reader, needle in [
        ("missing.png", read_rgb, "not found"),
        ("trunc.png", read_rgb, "not a readable image"),
        ("text.png", read_depth, "not a readable image"),
        ("d8.png", read_depth, "must be 16-bit"),
        ("c.png", read_depth, "single-channel"),
    ]:
        with pytest.raises(InputError) as info:
            reader(tmp_path / name)
        assert name in str(info.value) and needle in str(info.value)


def test_load_frame_names_the_mismatched_file(tmp_path: Path) -> None:
    rig = parse_rig(PLANTORV_RIG)
    write_rgb(tmp_path / "c.png", np.zeros((720, 1280, 3), np.uint8))
    write_depth(tmp_path / "d.png", np.zeros((480, 640), np.uint16))
    with pytest.raises(InputError) as info:
        load_frame(tmp_path / "c.png", tmp_path / "d.png", rig)
    assert "d.png" in str(info.value) and "640x480" in str(info.value) and "640x576" in str(info.value)
    write_rgb(tmp_path / "small.png", np.zeros((10, 10, 3), np.uint8))
    with pytest.raises(InputError) as info:
        load_frame(tmp_path / "small.png", tmp_path / "d.png", rig)
    assert "small.png" in str(info.value) and "1280x720" in str(info.value)


def test_scene_file_round_trip_and_errors(tmp_path: Path) -> None:
    scene = Scene(image_size=ImageSize(width=8, height=6))
    out = save_scene(scene, tmp_path / "sub" / "scene.json")
    assert load_scene(out) == scene
    bad = tmp_path / "bad.json"
    for text, needle in [
        ("{", "not valid JSON"),
        ("[]", "expected a JSON object"),
        ('{"image_size": {"width": 8, "height": 6}}', "objects: required field is missing"),
        ('{"image_size": {"width": 8, "height": 6}, "objects": [{"id": "a"}]}', "objects[0].tag"),
    ]:
        bad.write_text(text)
        with pytest.raises(SceneFileError) as info:
            load_scene(bad)
        assert "bad.json" in str(info.value) and needle in str(info.value)
    with pytest.raises(SceneFileError, match="not found"):
        load_scene(tmp_path / "nope.json")


def test_atomic_write_leaves_nothing_on_failure(tmp_path: Path) -> None:
    from plantorv.io.atomic import write_atomic

    def boom(p: Path) -> None:
        p.write_text("partial")
        raise RuntimeError("disk on fire")

    with pytest.raises(RuntimeError):
        write_atomic(tmp_path / "out.json", boom)
    assert list(tmp_path.iterdir()) == []
    write_text_atomic(tmp_path / "ok.txt", "done")
    assert (tmp_path / "ok.txt").read_text() == "done" and len(list(tmp_path.iterdir())) == 1


def test_dataset_layout_and_frame_ranges(tmp_path: Path) -> None:
    fp = frame_paths(tmp_path, 7)
    assert fp.rgb.name == "rgb_dataset_7.png" and fp.rgb_aruco.name == "rgb_dataset_aruco_7.png"
    assert parse_frame_range("1-3,7, 9-10") == [1, 2, 3, 7, 9, 10]
    with pytest.raises(InputError, match="--frames"):
        parse_frame_range("3-1")
    with pytest.raises(InputError, match="--frames"):
        parse_frame_range("a-b")


def test_scene_json_is_plain_json(tmp_path: Path) -> None:
    scene = Scene(image_size=ImageSize(width=8, height=6))
    data = json.loads((save_scene(scene, tmp_path / "s.json")).read_text())
    assert data["objects"] == [] and data["schema_version"] == "plantorv.scene/1"
