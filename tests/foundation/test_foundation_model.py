"""Data model: validation, JSON round-trips, masks and transforms (hypothesis)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pydantic import ValidationError

from plantorv.model import (
    CameraIntrinsics,
    ImageSize,
    ObjectAttributes,
    RGBDFrame,
    RGBDRig,
    RLEMask,
    Scene,
    SceneObject,
    Transform,
)
from plantorv.model.transform import nearest_rotation, orthonormality_error


def rotation_from_rotvec(v: np.ndarray) -> np.ndarray:
    import cv2

    r, _ = cv2.Rodrigues(np.asarray(v, dtype=float).reshape(3, 1))
    return np.asarray(r)


@settings(max_examples=60, deadline=None)
@given(arrays(np.bool_, st.tuples(st.integers(1, 17), st.integers(1, 23))))
def test_rle_round_trip(mask: np.ndarray) -> None:
    rle = RLEMask.encode(mask)
    assert np.array_equal(rle.decode(), mask)
    assert rle.area == int(mask.sum())
    again = RLEMask.model_validate_json(rle.model_dump_json())
    assert again == rle
    bbox = rle.bbox()
    if mask.any():
        ys, xs = np.nonzero(mask)
        assert bbox == (xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
    else:
        assert bbox is None


def test_rle_rejects_inconsistent_counts() -> None:
    with pytest.raises(ValidationError, match="add up"):
        RLEMask(size=(2, 2), counts=(1, 1))


rotvecs = arrays(np.float64, 3, elements=st.floats(-3.0, 3.0))
translations = arrays(np.float64, 3, elements=st.floats(-5.0, 5.0))


@settings(max_examples=80, deadline=None)
@given(rotvecs, translations, rotvecs, translations, arrays(np.float64, (4, 3), elements=st.floats(-2, 2)))
def test_transform_algebra(r1: np.ndarray, t1: np.ndarray, r2: np.ndarray, t2: np.ndarray, pts: np.ndarray) -> None:
    a = Transform.from_rt(rotation_from_rotvec(r1), t1)
    b = Transform.from_rt(rotation_from_rotvec(r2), t2)
    # composition applies right to left, inverse undoes, the matrix form agrees
    assert np.allclose((a @ b).apply(pts), a.apply(b.apply(pts)), atol=1e-9)
    assert np.allclose(a.inverse().apply(a.apply(pts)), pts, atol=1e-9)
    assert np.allclose((a @ b).matrix(), a.matrix() @ b.matrix(), atol=1e-9)
    assert Transform.model_validate_json(a.model_dump_json()).apply(pts) == pytest.approx(a.apply(pts))


def test_transform_rejects_non_orthonormal_rotation() -> None:
    # The Femto Mega factory R with its R[0][0] transcription slip: beyond tolerance.
    bad = [[0.994558, -0.00445435, 0.00197944], [0.00422393, 0.99455, 0.104173], [-0.00243268, -0.104163, 0.994557]]
    with pytest.raises(ValidationError, match="not orthonormal"):
        Transform(rotation=bad)
    # A reflection is not a rotation either.
    with pytest.raises(ValidationError, match="not orthonormal"):
        Transform(rotation=[[1, 0, 0], [0, 1, 0], [0, 0, -1]])


def test_transform_snaps_small_rounding_to_a_rotation() -> None:
    r = rotation_from_rotvec(np.array([0.1, -0.4, 0.7]))
    noisy = r + 1e-5 * np.array([[1, -2, 0.5], [0.3, 0.1, -1], [2, 0, 1]])
    t = Transform(rotation=noisy.tolist())
    assert orthonormality_error(t.R) < 1e-12
    assert np.allclose(t.R, nearest_rotation(noisy))
    assert np.allclose(t.R, r, atol=1e-4)


def _femto_depth() -> CameraIntrinsics:
    return CameraIntrinsics(
        width=640, height=576, fx=504.676, fy=504.768, cx=324.94, cy=339.187,
        distortion_model="rational_polynomial",
        distortion=(20.449, 9.65474, 5.12616e-05, -8.77438e-06, 0.311488, 20.7575, 16.556, 2.11015),
    )


def test_undistortion_inverts_the_rational_model_over_the_whole_image() -> None:
    cam = _femto_depth()
    uv = cam.pixel_grid()[::7]
    xy = cam.pixel_to_normalized(uv)
    assert not np.isnan(xy).any()
    back = cam.project(np.c_[xy, np.ones(len(xy))])
    assert np.max(np.abs(back - uv)) < 1e-4


def test_projection_matches_opencv() -> None:
    import cv2

    cam = _femto_depth()
    rng = np.random.default_rng(3)
    pts = np.c_[rng.uniform(-0.4, 0.4, (200, 2)), rng.uniform(0.5, 2.0, 200)]
    ours = cam.project(pts)
    ref, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), cam.K(), cam.dist_coeffs())
    assert np.max(np.abs(ours - ref.reshape(-1, 2))) < 1e-6


def test_deproject_inverts_project() -> None:
    cam = CameraIntrinsics(width=1920, height=1080, fx=1120.5, fy=1120.2, cx=963.2, cy=530.3,
                           distortion_model="plumb_bob", distortion=(0.0767, -0.1042, 0.0001, -0.00007, 0.042))
    pts = np.array([[0.1, -0.05, 0.9], [-0.3, 0.2, 1.4], [0.0, 0.0, 0.6]])
    uv = cam.project(pts)
    assert np.allclose(cam.deproject(uv, pts[:, 2]), pts, atol=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"fx": -5.0}, "focal length"),
        ({"width": 0}, "positive"),
        ({"distortion_model": "none", "distortion": (0.1,)}, "does not fit"),
        ({"distortion_model": "plumb_bob", "distortion": (0.1, 0, 0, 0, 0, 0.3)}, "plumb_bob takes 5"),
        ({"cx": math.nan}, "finite"),
    ],
)
def test_intrinsics_validation(kwargs: dict[str, object], needle: str) -> None:
    base: dict[str, object] = {"width": 64, "height": 48, "fx": 50.0, "fy": 50.0, "cx": 32.0, "cy": 24.0}
    base.update(kwargs)
    with pytest.raises(ValidationError, match=needle):
        CameraIntrinsics(**base)  # type: ignore[arg-type]


def test_scaled_intrinsics_keep_pixel_centre_convention() -> None:
    cam = CameraIntrinsics(width=640, height=360, fx=373.497, fy=373.414, cx=320.734, cy=176.424)
    big = cam.scaled(1920, 1080)
    assert big.fx == pytest.approx(1120.491)
    assert big.cx == pytest.approx(963.202)
    assert big.cy == pytest.approx(530.272)


def _small_rig(registered: bool = False) -> RGBDRig:
    color = CameraIntrinsics(width=8, height=6, fx=10, fy=10, cx=4, cy=3)
    if registered:
        return RGBDRig(color=color)
    depth = CameraIntrinsics(width=4, height=3, fx=5, fy=5, cx=2, cy=1.5)
    return RGBDRig(color=color, depth=depth, T_color_depth=Transform(translation_m=(0.03, 0, 0)))


def test_frame_json_round_trip_and_size_checks() -> None:
    rig = _small_rig()
    rgb = np.random.default_rng(0).integers(0, 255, (6, 8, 3), dtype=np.uint8)
    depth = np.arange(12, dtype=np.uint16).reshape(3, 4) * 100
    frame = RGBDFrame(rig=rig, rgb=rgb, depth=depth, name="f1")
    again = RGBDFrame.model_validate_json(frame.model_dump_json())
    assert np.array_equal(again.rgb, rgb) and np.array_equal(again.depth, depth) and again.rig == rig
    assert not frame.depth_registered
    assert np.isnan(frame.depth_m()[0, 0]) and frame.depth_m()[2, 3] == pytest.approx(1.1)
    # depth already registered (colour size) is accepted; any other size is refused with both sizes named
    assert RGBDFrame(rig=rig, rgb=rgb, depth=np.ones((6, 8), np.uint16)).depth_registered
    with pytest.raises(ValidationError, match="depth image is 5x3 but the rig's depth camera is 4x3"):
        RGBDFrame(rig=rig, rgb=rgb, depth=np.ones((3, 5), np.uint16))
    with pytest.raises(ValidationError, match="uint16"):
        RGBDFrame(rig=rig, rgb=rgb, depth=np.ones((3, 4), np.uint8))


def test_rig_needs_extrinsic_for_separate_depth_camera() -> None:
    with pytest.raises(ValidationError, match="depth_to_color"):
        RGBDRig(color=_small_rig().color, depth=_small_rig().depth)


def _object(oid: str = "obj_1", **kw: object) -> SceneObject:
    mask = np.zeros((6, 8), bool)
    mask[1:3, 2:5] = True
    base: dict[str, object] = dict(
        id=oid, tag="Red block", description="a red block left of the tray",
        attributes=ObjectAttributes(color="red", shape="block", size_class="small"),
        bbox=(2, 1, 3, 2), centroid_px=(3.0, 1.5), depth_mm=812.0, depth_method="mask-median",
        depth_spread_mm=1.5, position_camera_m=(0.01, 0.02, 0.81), position_base_m=(0.3, 0.0, 0.02),
        size_m=(0.04, 0.04, 0.04), grasp_px=(3.0, 1.0), grasp_depth_mm=805.0, confidence=0.9,
        mask=RLEMask.encode(mask),
    )
    base.update(kw)
    return SceneObject(**base)  # type: ignore[arg-type]


def test_scene_round_trip_and_required_keys() -> None:
    scene = Scene(image_size=ImageSize(width=8, height=6), rig=_small_rig(), objects=(_object(), _object("obj_2")))
    data = json.loads(scene.model_dump_json())
    for key in ("id", "tag", "description", "bbox", "centroid_px", "depth_mm", "depth_method",
                "position_camera_m", "position_base_m", "size_m", "mask"):
        assert key in data["objects"][0]
    assert Scene.model_validate(data) == scene
    assert "obj_2" in scene.summary() and "812 mm" in scene.summary()


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        (lambda d: d["objects"].append(dict(d["objects"][0])), "duplicate object id"),
        (lambda d: d.update(schema_version="plantorv.scene/99"), "unsupported scene schema"),
        (lambda d: d["objects"][0].update(depth_method="guess"), "unknown depth method"),
        (lambda d: d["objects"][0].update(bbox=[0, 0, -1, 2]), "non-negative"),
    ],
)
def test_scene_validation(change: object, needle: str) -> None:
    scene = Scene(image_size=ImageSize(width=8, height=6), objects=(_object(),))
    data = json.loads(scene.model_dump_json())
    change(data)  # type: ignore[operator]
    with pytest.raises(ValidationError, match=needle):
        Scene.model_validate(data)


def test_scene_rejects_nan_positions_and_wrong_mask_size() -> None:
    with pytest.raises(ValidationError, match="non-finite"):
        _object(position_base_m=(math.nan, 0.0, 0.0))
    big = RLEMask.encode(np.zeros((7, 8), bool))
    with pytest.raises(ValidationError, match="mask is 8x7"):
        Scene(image_size=ImageSize(width=8, height=6), objects=(_object(mask=big),))
