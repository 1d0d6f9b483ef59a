"""Camera-to-base calibration against rendered markers with a known T_base_camera."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from plantorv.errors import InputError
from plantorv.execution import calibration as cal
from plantorv.execution.mock import MockRobot
from plantorv.execution.poses import TcpPose, matrix_to_rotvec, rotvec_to_matrix
from plantorv.io.images import write_rgb
from plantorv.io.rigfile import load_rig
from plantorv.model.transform import Transform
from plantorv.sim.rig import default_rig, rig_to_dict
from tests.conftest import assert_one_line_error

RIG = default_rig(scale=1.0)  # the Femto Mega's 1920x1080 colour camera
assert RIG.T_base_camera is not None
TRUTH = RIG.T_base_camera
BASE_MARKER = Transform.from_rt(np.eye(3), np.array([0.10, 0.12, 0.0]))
ON_GRIPPER = Transform.from_rt(np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.035, -0.03]))  # faces up when the tool points down


def _rot_err_deg(a: Transform, b: Transform) -> float:
    return math.degrees(float(np.linalg.norm(matrix_to_rotvec(a.R.T @ b.R))))


def _base_image() -> np.ndarray:
    return cal.render_marker(RIG.color, TRUTH.inverse() @ BASE_MARKER, 0.12, supersample=4)


def _mock_observations(n: int = 10) -> tuple[list[TcpPose], list[np.ndarray]]:
    """The mock robot drives the gripper through n poses; the camera sees the marker on it at each."""
    rng = np.random.default_rng(3)
    robot = MockRobot()
    poses, images = [], []
    robot.setup()
    try:
        for _ in range(n):
            p = TcpPose.top_down(0.28 + rng.uniform(-0.08, 0.08), rng.uniform(-0.12, 0.12), 0.12 + rng.uniform(0, 0.1), rng.uniform(-0.8, 0.8))
            tilted = Transform.from_rt(p.rotation @ rotvec_to_matrix(rng.uniform(-0.3, 0.3, 3)), p.position_m)
            robot.move_l(TcpPose.from_transform(tilted), 0.25, 1.0)
            while not robot.motion_done():
                robot.advance(0.05)
            reached = robot.tcp_pose()
            poses.append(reached)
            images.append(cal.render_marker(RIG.color, TRUTH.inverse() @ reached.transform() @ ON_GRIPPER, 0.08, supersample=4))
    finally:
        robot.close()
    return poses, images


def test_base_marker_recovers_the_camera_pose() -> None:
    res = cal.from_base_marker(_base_image(), RIG.color, BASE_MARKER, 0.12)
    assert np.linalg.norm(res.T_base_camera.t - TRUTH.t) < 0.003  # 3 mm at 0.9 m from one 12 cm marker
    assert _rot_err_deg(res.T_base_camera, TRUTH) < 0.15
    assert res.residual_value < 0.2 and "px" in res.residual


def test_eye_to_hand_with_mock_robot_poses_recovers_the_camera_pose() -> None:
    poses, images = _mock_observations()
    res = cal.eye_to_hand_from_images(images, poses, RIG.color, 0.08)
    assert np.linalg.norm(res.T_base_camera.t - TRUTH.t) < 0.005
    assert _rot_err_deg(res.T_base_camera, TRUTH) < 0.25
    assert res.observations >= 8 and res.residual_value < 5.0


def test_eye_to_hand_exact_poses_is_exact() -> None:
    rng = np.random.default_rng(0)
    tcp = [Transform.from_rt(rotvec_to_matrix(rng.uniform(-0.5, 0.5, 3)) @ np.diag([1.0, -1.0, -1.0]), rng.uniform(-0.2, 0.3, 3)) for _ in range(6)]
    seen = [TRUTH.inverse() @ t @ ON_GRIPPER for t in tcp]
    res = cal.eye_to_hand(tcp, seen)
    assert res.T_base_camera.matrix() == pytest.approx(TRUTH.matrix(), abs=1e-6)
    assert res.residual_value < 1e-3
    with pytest.raises(InputError, match="at least 3"):
        cal.eye_to_hand(tcp[:2], seen[:2])


def _rig_file(tmp_path: Path) -> Path:
    data = rig_to_dict(RIG)
    data["T_base_camera"] = {"rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "translation_m": [0, 0, 1]}  # stale
    data["notes"] = "keep me"
    p = tmp_path / "rig.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


def test_cli_calibrate_from_base_marker_updates_only_T_base_camera(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rig = _rig_file(tmp_path)
    img = tmp_path / "marker.png"
    write_rgb(img, _base_image())
    r = cli("calibrate", rig, "--image", img, "--marker-offset", "0.10,0.12,0.0", "--marker-size", "0.12")
    assert r.code == 0, r.err
    assert "residual" in r.out and "px" in r.out
    loaded = load_rig(rig)
    assert loaded.T_base_camera is not None and np.linalg.norm(loaded.T_base_camera.t - TRUTH.t) < 0.003
    assert yaml.safe_load(rig.read_text())["notes"] == "keep me"
    assert loaded.color == RIG.color


def test_cli_calibrate_eye_to_hand(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rig = _rig_file(tmp_path)
    poses, images = _mock_observations(8)
    obs = []
    for i, (p, im) in enumerate(zip(poses, images, strict=True)):
        write_rgb(tmp_path / f"obs{i}.png", im)
        obs.append({"image": f"obs{i}.png", "T_base_tcp_ur": list(p.T_base_tcp_ur)})
    (tmp_path / "obs.json").write_text(json.dumps(obs))
    out = tmp_path / "calibrated.yaml"
    r = cli("calibrate", rig, "--observations", tmp_path / "obs.json", "--marker-size", "0.08", "-o", out)
    assert r.code == 0, r.err
    assert "eye-to-hand" in r.out and "mm" in r.out
    got = load_rig(out).T_base_camera
    assert got is not None and np.linalg.norm(got.t - TRUTH.t) < 0.006
    assert load_rig(rig).T_base_camera != got  # -o leaves the input alone


def test_cli_calibrate_bad_inputs(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    rig = _rig_file(tmp_path)
    before = rig.read_text()
    blank = tmp_path / "blank.png"
    write_rgb(blank, np.full((RIG.color.height, RIG.color.width, 3), 128, np.uint8))
    assert_one_line_error(cli("calibrate", rig, "--image", blank, "--marker-offset", "0,0,0"), "blank.png", "marker id 2", "not found")
    assert_one_line_error(cli("calibrate", rig), "either --image")
    assert_one_line_error(cli("calibrate", rig, "--image", blank), "--marker-offset")
    assert_one_line_error(cli("calibrate", rig, "--image", blank, "--marker-offset", "1,2"), "--marker-offset", "'1,2'")
    assert_one_line_error(cli("calibrate", rig, "--image", blank, "--marker-offset", "0,0,0", "--dictionary", "DICT_9X9"), "DICT_9X9")
    assert_one_line_error(cli("calibrate", rig, "--observations", tmp_path / "none.json"), "none.json", "not found")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps([{"image": "x.png"}]))
    assert_one_line_error(cli("calibrate", rig, "--observations", bad), "T_base_tcp_ur")
    assert rig.read_text() == before  # no failed run touched the rig file
