"""calibrate warns when its answer cannot be right (issue #15): a marker size that is not the dataset's,
or that the depth image contradicts, and a camera pose no UR3 rig has. A marker pose cannot see a wrong
size on its own: the reprojection residual stays as small."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from plantorv.execution import calibration as cal
from plantorv.execution import calibration_checks as checks
from plantorv.io.images import write_depth, write_rgb
from plantorv.io.rigfile import load_rig
from plantorv.model.transform import Transform
from plantorv.sim.rig import default_rig

RIG = default_rig(scale=1.0)
assert RIG.T_base_camera is not None
TRUTH = RIG.T_base_camera
BASE_MARKER = Transform.from_rt(np.eye(3), np.array([0.10, 0.12, 0.0]))
SIDE = 0.12


def _colour_only_rig(tmp_path: Path) -> Path:
    c = RIG.color
    p = tmp_path / "rig.yaml"
    p.write_text(yaml.safe_dump({"name": "cam", "unit_m": 0.001, "color": {
        "width": c.width, "height": c.height, "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy}}), encoding="utf-8")
    return p


def _scene(tmp_path: Path) -> tuple[Path, Path, Path]:
    """The marker image, a registered depth image of the marker's distance, the rig."""
    rig = _colour_only_rig(tmp_path)
    color = load_rig(rig).color
    t_camera_marker = TRUTH.inverse() @ BASE_MARKER
    img = tmp_path / "marker.png"
    write_rgb(img, cal.render_marker(color, t_camera_marker, SIDE, supersample=2))
    depth = tmp_path / "depth.png"
    write_depth(depth, np.full((color.height, color.width), round(1000 * float(t_camera_marker.t[2])), np.uint16))
    return img, depth, rig


def test_a_wrong_marker_size_is_caught_by_the_depth_image(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    img, depth, rig = _scene(tmp_path)
    r = cli("calibrate", rig, "--image", img, "--depth", depth, "--marker-offset", "0.10,0.12,0.0", "--marker-size", "0.05")
    assert r.code == 0, r.err
    assert "plantorv: warning: the depth image puts the marker" in r.err
    implied = float(r.err.split("its side looks like ")[1].split(" m")[0])
    assert implied == pytest.approx(SIDE, abs=0.004)
    r = cli("calibrate", rig, "--image", img, "--depth", depth, "--marker-offset", "0.10,0.12,0.0", "--marker-size", str(SIDE))
    assert r.code == 0 and "warning" not in r.err, r.err


def test_the_datasets_marker_size_is_the_default_and_a_different_one_is_warned(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    img, _, rig = _scene(tmp_path)
    (tmp_path / "aruco.yaml").write_text(yaml.safe_dump({"marker_side_m": SIDE}), encoding="utf-8")
    r = cli("calibrate", rig, "--image", img, "--marker-offset", "0.10,0.12,0.0")
    assert r.code == 0, r.err
    assert f"marker size {SIDE:g} m from" in r.out
    t = load_rig(rig).T_base_camera
    assert t is not None and np.linalg.norm(t.t - TRUTH.t) < 0.003
    r = cli("calibrate", rig, "--image", img, "--marker-offset", "0.10,0.12,0.0", "--marker-size", "0.2")
    assert r.code == 0 and "differs from the 0.12 m of" in r.err and "scales by 1.67" in r.err, r.err


def test_the_datasets_base_marker_pose_can_be_the_offset(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    img, _, rig = _scene(tmp_path)
    pose = {"rotation": [list(r) for r in BASE_MARKER.rotation], "translation_m": list(BASE_MARKER.translation_m)}
    (tmp_path / "aruco.yaml").write_text(yaml.safe_dump({"marker_side_m": SIDE, "T_base_base_marker": pose}), encoding="utf-8")
    r = cli("calibrate", rig, "--image", img, "--marker-offset", "dataset")
    assert r.code == 0, r.err
    t = load_rig(rig).T_base_camera
    assert t is not None and np.linalg.norm(t.t - TRUTH.t) < 0.003


def test_no_size_anywhere_says_what_it_assumed(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    img, _, rig = _scene(tmp_path)
    r = cli("calibrate", rig, "--image", img, "--marker-offset", "0.10,0.12,0.0")
    assert r.code == 0 and "assumed a 0.05 m marker" in r.err, r.err


def test_implausible_poses_are_named() -> None:
    assert checks.pose_warnings(TRUTH, 0.2) == []
    far = Transform.from_rt(TRUTH.R, TRUTH.t * 3.0)
    assert any("from the robot base" in w for w in checks.pose_warnings(far))
    below = Transform.from_rt(TRUTH.R, np.array([TRUTH.t[0], TRUTH.t[1], -0.3]))
    assert any("at or below the table" in w for w in checks.pose_warnings(below))
    up = Transform.from_rt(np.eye(3), TRUTH.t)  # optical axis along base z
    assert any("looks upwards" in w for w in checks.pose_warnings(up))
    assert not any("looks upwards" in w for w in checks.pose_warnings(TRUTH))
    assert any("residual" in w for w in checks.pose_warnings(TRUTH, 3.0))


def test_depth_implied_side_scales_with_the_distance() -> None:
    corners = np.array([[100.0, 100.0], [140.0, 100.0], [140.0, 140.0], [100.0, 140.0]])
    pose = Transform.from_rt(np.eye(3), np.array([0.0, 0.0, 0.5]))
    assert checks.depth_implied_side(corners, pose, 0.05, np.full((300, 300), 0.8)) == pytest.approx(0.08)
    assert checks.depth_implied_side(corners, pose, 0.05, np.full((300, 300), np.nan)) is None
