"""Registration: analytic planes, cv2.registerDepth agreement, z-buffer, distortion round trip, errors."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from plantorv.errors import InputError
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform
from plantorv.perception.registration import ray_grid, register_depth, register_frame

DEPTH = CameraIntrinsics(width=160, height=144, fx=126.0, fy=126.0, cx=80.0, cy=72.0)
COLOR = CameraIntrinsics(width=480, height=270, fx=280.0, fy=280.0, cx=240.0, cy=135.0,
                         distortion_model="plumb_bob", distortion=(0.0767, -0.104, 0.0001, -0.00007, 0.042))
EXTRINSIC = Transform.from_rt(cv2.Rodrigues(np.array([0.05, -0.02, 0.01]))[0], np.array([-0.0326, -0.0008, 0.002]))


def _rig(depth: CameraIntrinsics = DEPTH) -> RGBDRig:
    return RGBDRig(color=COLOR, depth=depth, T_color_depth=EXTRINSIC)


def _plane_depth(cam: CameraIntrinsics, n: np.ndarray, d: float) -> np.ndarray:
    """Axial depth of the plane n·p + d = 0 seen by ``cam`` (rays of the undistorted grid)."""
    g = ray_grid(cam)
    denom = n[0] * g.x + n[1] * g.y + n[2]
    return (-d / denom).astype(np.float64)


def test_plane_registers_to_its_analytic_colour_depth() -> None:
    n_d = np.array([0.0, -0.5, -1.0]) / np.linalg.norm([0.0, -0.5, -1.0])
    depth = _plane_depth(DEPTH, n_d, 0.8)  # tilted plane about 0.8 m away
    reg = register_depth(depth.astype(np.float32), _rig())
    # The same plane in the colour frame: n_c = R n_d, d_c = d - n_c·t.
    n_c = EXTRINSIC.R @ n_d
    d_c = 0.8 - n_c @ EXTRINSIC.t
    expected = _plane_depth(COLOR, n_c, d_c)
    ok = np.isfinite(reg)
    assert ok.mean() > 0.5
    core = cv2.erode(ok.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
    assert ok[core].mean() > 0.999  # the footprint splat leaves no holes inside the covered area
    err = np.abs(reg[core] - expected[core])
    # A footprint spans ~2 colour pixels of a tilted plane: error is a fraction of a mm per mm of slope.
    assert np.median(err) < 1e-3 and err.max() < 6e-3


def test_matches_cv2_register_depth_where_both_are_valid() -> None:
    depth = np.full((DEPTH.height, DEPTH.width), 0.9, np.float32)
    depth[40:90, 50:110] = 0.6
    ours = register_depth(depth, _rig())
    theirs = cv2.registerDepth(DEPTH.K(), COLOR.K(), COLOR.dist_coeffs(), EXTRINSIC.matrix(), depth,
                               (COLOR.width, COLOR.height), depthDilation=False)
    both = np.isfinite(ours) & (theirs > 0)
    assert both.sum() > 0.1 * both.size
    diff = np.abs(ours[both] - theirs[both])
    assert np.median(diff) < 1e-4
    assert np.mean(diff < 5e-3) > 0.99  # disagreement only on the few pixels at the occlusion edge
    # cv2's plain forward splat leaves holes where ours is filled.
    assert np.isfinite(ours).sum() > (theirs > 0).sum()


def test_zbuffer_keeps_the_nearest_surface() -> None:
    depth = np.full((DEPTH.height, DEPTH.width), 1.0, np.float32)
    depth[60:84, 70:90] = 0.5
    reg = register_depth(depth, _rig())
    near = reg < 0.7
    assert near.any()
    ys, xs = np.nonzero(near)
    inner = reg[ys.min() + 3 : ys.max() - 3, xs.min() + 3 : xs.max() - 3]
    assert np.all(inner < 0.7)  # background points projecting onto the foreground never win
    # No bleeding: beyond two pixels from the foreground silhouette everything is background.
    grown = cv2.dilate(near.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    assert np.all(reg[~grown & np.isfinite(reg)] > 0.9)


def test_rational_undistortion_round_trips() -> None:
    from plantorv.io.rigfile import load_rig

    femto = load_rig("femto-mega").depth
    assert femto is not None
    cam = femto.scaled(160, 144)
    g = ray_grid(cam)
    xy = np.stack([g.x.ravel(), g.y.ravel()], axis=-1).astype(np.float64)
    ok = np.isfinite(xy).all(axis=1)
    d = cam.distort(xy[ok])
    uv = np.stack([cam.fx * d[:, 0] + cam.cx, cam.fy * d[:, 1] + cam.cy], axis=-1)
    assert ok.mean() > 0.95
    assert np.abs(uv - cam.pixel_grid()[ok]).max() < 1e-3


def test_registered_rig_skips_registration_and_gives_points() -> None:
    rig = RGBDRig(color=COLOR)
    depth = np.full((COLOR.height, COLOR.width), 750, np.uint16)
    depth[0, 0] = 0
    reg = register_frame(RGBDFrame(rig=rig, rgb=np.zeros((270, 480, 3), np.uint8), depth=depth))
    assert np.isnan(reg.depth_m[0, 0]) and np.allclose(reg.depth_m[1:], 0.75)
    assert reg.points_camera.shape == (270, 480, 3)
    assert np.allclose(reg.points_camera[..., 2][1:], 0.75)


def test_depth_size_mismatch_is_an_input_error() -> None:
    with pytest.raises(InputError, match="rig's depth camera is 160x144"):
        register_depth(np.ones((100, 100), np.float32), _rig())
