"""Camera-to-base calibration: ``T_base_camera`` from ArUco markers.

(a) one marker fixed at a known offset on the robot base: ``T_base_camera = T_base_marker ·
    T_camera_marker⁻¹``, with ``T_camera_marker`` from ``solvePnP(SOLVEPNP_IPPE_SQUARE)``;
(b) eye-to-hand: a marker on the gripper seen at several robot poses; OpenCV's hand-eye solver gets
    the inverted robot poses (base→gripper), which turns its eye-in-hand result into camera→base.
The residual is reported: reprojection error for (a), the spread of the solved marker-on-gripper
transform across poses for (b).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from plantorv.errors import InputError, RigError
from plantorv.execution.poses import TcpPose, matrix_to_rotvec
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.transform import Transform, nearest_rotation

DEFAULT_DICTIONARY = "DICT_6X6_250"
DEFAULT_MARKER_ID = 2
HAND_EYE_METHODS = {"tsai": "CALIB_HAND_EYE_TSAI", "park": "CALIB_HAND_EYE_PARK", "horaud": "CALIB_HAND_EYE_HORAUD",
                    "andreff": "CALIB_HAND_EYE_ANDREFF", "daniilidis": "CALIB_HAND_EYE_DANIILIDIS"}


@dataclass(frozen=True, slots=True)
class CalibrationResult:
    T_base_camera: Transform  # noqa: N815
    method: str
    observations: int
    residual: str  # human-readable residual with units
    residual_value: float


def dictionary(name: str) -> Any:
    code = getattr(cv2.aruco, name, None)
    if not name.startswith("DICT_") or code is None:
        raise InputError(f"unknown ArUco dictionary {name!r}; e.g. DICT_6X6_250, DICT_4X4_50, DICT_7X7_50", field="--dictionary")
    return cv2.aruco.getPredefinedDictionary(code)


def marker_object_points(side_m: float) -> np.ndarray:
    """Corner order of ArUco detections (top-left, top-right, bottom-right, bottom-left), marker frame z out of the face."""
    h = side_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def detect(image_rgb: np.ndarray, dict_name: str, marker_id: int, source: str = "image") -> np.ndarray:
    gray = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2GRAY) if image_rgb.ndim == 3 else image_rgb
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX  # pose accuracy lives on corner accuracy
    detector = cv2.aruco.ArucoDetector(dictionary(dict_name), params)
    corners, ids, _ = detector.detectMarkers(gray)
    found = [] if ids is None else [int(i) for i in ids.ravel()]
    if marker_id not in found:
        seen = ", ".join(map(str, sorted(found))) or "none"
        raise InputError(f"ArUco marker id {marker_id} ({dict_name}) not found (markers seen: {seen})", source=source)
    return np.asarray(corners[found.index(marker_id)], dtype=np.float64).reshape(4, 2)


def marker_pose(corners: np.ndarray, side_m: float, cam: CameraIntrinsics) -> tuple[Transform, float]:
    """``T_camera_marker`` and the RMS reprojection error in pixels."""
    obj = marker_object_points(side_m)
    ok, rvec, tvec = cv2.solvePnP(obj, corners, cam.K(), cam.dist_coeffs(), flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        raise InputError("solvePnP failed on the marker corners")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, cam.K(), cam.dist_coeffs())
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - corners) ** 2, axis=1))))
    rot, _ = cv2.Rodrigues(rvec)
    return Transform.from_rt(rot, tvec.reshape(3)), err


def from_base_marker(image_rgb: np.ndarray, cam: CameraIntrinsics, T_base_marker: Transform, side_m: float,  # noqa: N803
                     marker_id: int = DEFAULT_MARKER_ID, dict_name: str = DEFAULT_DICTIONARY, source: str = "image") -> CalibrationResult:
    corners = detect(image_rgb, dict_name, marker_id, source)
    t_cam_marker, err = marker_pose(corners, side_m, cam)
    return CalibrationResult(T_base_marker @ t_cam_marker.inverse(), "base-marker", 1, f"{err:.3f} px reprojection RMS", err)


def _solve_hand_eye(T_base_tcp: list[Transform], T_camera_marker: list[Transform], flag: int) -> Transform:  # noqa: N803
    inv = [t.inverse() for t in T_base_tcp]  # base→gripper makes OpenCV's solver return camera→base
    r_cam, t_cam = cv2.calibrateHandEye(
        [t.R for t in inv], [t.t.reshape(3, 1) for t in inv],
        [t.R for t in T_camera_marker], [t.t.reshape(3, 1) for t in T_camera_marker], method=flag,
    )
    r = nearest_rotation(np.asarray(r_cam))
    if not np.all(np.isfinite(r)) or np.linalg.det(r) < 0.5:
        raise InputError("the hand-eye solve is degenerate: vary the gripper's orientation more between observations")
    return Transform.from_rt(r, np.asarray(t_cam).reshape(3))


def _deviations(T_base_tcp: list[Transform], T_camera_marker: list[Transform], t_base_cam: Transform) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
    """Per observation: (mm, deg) distance of its implied marker-on-gripper transform from the medoid."""
    implied = [b.inverse() @ t_base_cam @ m for b, m in zip(T_base_tcp, T_camera_marker, strict=True)]
    ts = np.array([t.t for t in implied])
    rot = np.array([[math.degrees(float(np.linalg.norm(matrix_to_rotvec(a.R.T @ b.R)))) for b in implied] for a in implied])
    ref = int(np.argmin(rot.sum(axis=1)))
    mm = np.linalg.norm(ts - np.median(ts, axis=0), axis=1) * 1000
    return mm, rot[ref]


def eye_to_hand(T_base_tcp: list[Transform], T_camera_marker: list[Transform], method: str = "park",  # noqa: N803
                outlier_mm: float = 10.0, outlier_deg: float = 2.0) -> CalibrationResult:
    """Solve ``T_base_camera`` from pairs (robot TCP pose, marker-on-gripper pose seen by the camera).

    A marker seen at a grazing angle can come back mirrored (the planar pose ambiguity); such an
    observation disagrees with the rest, so the worst one is dropped and the solve repeated while any
    exceeds ``outlier_mm`` / ``outlier_deg`` (keeping at least 4).
    """
    if len(T_base_tcp) != len(T_camera_marker) or len(T_base_tcp) < 3:
        raise InputError(f"eye-to-hand calibration needs at least 3 paired observations, got {len(T_base_tcp)}")
    if method not in HAND_EYE_METHODS:
        raise InputError(f"unknown hand-eye method {method!r}; one of {', '.join(HAND_EYE_METHODS)}", field="--method")
    flag = getattr(cv2, HAND_EYE_METHODS[method])
    tcp, seen = list(T_base_tcp), list(T_camera_marker)
    dropped = 0
    while True:
        t_base_cam = _solve_hand_eye(tcp, seen, flag)
        mm, deg = _deviations(tcp, seen, t_base_cam)
        score = np.maximum(mm / outlier_mm, deg / outlier_deg)
        worst = int(np.argmax(score))
        if score[worst] <= 1.0 or len(tcp) <= 4:
            break
        del tcp[worst], seen[worst]
        dropped += 1
    rms_mm = float(np.sqrt(np.mean(mm**2)))
    note = f"; {dropped} inconsistent observation(s) dropped" if dropped else ""
    return CalibrationResult(t_base_cam, f"eye-to-hand ({method})", len(tcp),
                             f"{rms_mm:.2f} mm RMS / {float(deg.max()):.3f} deg max spread of the marker-on-gripper transform{note}",
                             rms_mm)


def eye_to_hand_from_images(images: list[np.ndarray], poses: list[TcpPose], cam: CameraIntrinsics, side_m: float,
                            marker_id: int = DEFAULT_MARKER_ID, dict_name: str = DEFAULT_DICTIONARY,
                            method: str = "park", sources: list[str] | None = None) -> CalibrationResult:
    seen = [marker_pose(detect(img, dict_name, marker_id, (sources or [])[i] if sources else f"image {i}"), side_m, cam)[0]
            for i, img in enumerate(images)]
    return eye_to_hand([p.transform() for p in poses], seen, method)


def write_T_base_camera(rig_path: Path, T_base_camera: Transform, out: Path | None = None) -> Path:  # noqa: N802, N803
    """Set ``T_base_camera`` in a plantorv rig YAML, keeping every other key; atomic."""
    from plantorv.io.atomic import write_text_atomic
    from plantorv.io.rigfile import parse_rig

    try:
        data = yaml.safe_load(rig_path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise RigError(f"cannot read rig file: {' '.join(str(exc).split())}", source=rig_path) from exc
    if not isinstance(data, dict) or "color" not in data:
        raise RigError("calibrate writes plantorv rig files (with a 'color' section); convert the file first", source=rig_path)
    data["T_base_camera"] = {
        "rotation": [[round(float(v), 12) for v in row] for row in T_base_camera.R],
        "translation_m": [round(float(v), 9) for v in T_base_camera.t],
    }
    text = yaml.safe_dump(data, sort_keys=False)
    target = out or rig_path
    parse_rig(text, source=str(target))  # never write a file that would not load
    return write_text_atomic(target, text)


def render_marker(cam: CameraIntrinsics, T_camera_marker: Transform, side_m: float, marker_id: int = DEFAULT_MARKER_ID,  # noqa: N803
                  dict_name: str = DEFAULT_DICTIONARY, background: np.ndarray | None = None, px: int = 240,
                  supersample: int = 4) -> np.ndarray:
    """An RGB image of a marker (with its white quiet zone) at ``T_camera_marker``: projectPoints + warp,
    rendered ``supersample`` times larger and area-averaged down so edges are anti-aliased like a lens."""
    bits = cv2.aruco.generateImageMarker(dictionary(dict_name), marker_id, px)
    pad = px // 4
    tile = cv2.copyMakeBorder(bits, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)
    obj = marker_object_points(side_m * (px + 2 * pad) / px)
    rvec, _ = cv2.Rodrigues(T_camera_marker.R)
    uv, _ = cv2.projectPoints(obj, rvec, T_camera_marker.t, cam.K(), cam.dist_coeffs())
    k = max(1, int(supersample))
    corners = uv.reshape(4, 2)
    out = np.full((cam.height, cam.width, 3), 90, np.uint8) if background is None else background.copy()
    # Only the marker's bounding box is rendered at the fine resolution (cost follows the marker size).
    x0, y0 = np.maximum(np.floor(corners.min(axis=0)).astype(int) - 2, 0)
    x1, y1 = np.minimum(np.ceil(corners.max(axis=0)).astype(int) + 3, [cam.width, cam.height])
    if x1 <= x0 or y1 <= y0:
        return out
    # Pixel centres of the fine grid: fine = k * (coarse - roi origin + 0.5) - 0.5.
    dst = (corners - np.array([x0, y0]) + 0.5) * k - 0.5
    n = px + 2 * pad - 0.5  # tile edges lie half a pixel outside the corner pixel centres
    src = np.array([[-0.5, -0.5], [n, -0.5], [n, n], [-0.5, n]], dtype=np.float32)
    h = cv2.getPerspectiveTransform(src, dst.astype(np.float32))
    w, hgt = int(x1 - x0), int(y1 - y0)
    size = (w * k, hgt * k)
    warped = cv2.warpPerspective(tile, h, size, flags=cv2.INTER_LINEAR, borderValue=0).astype(np.float32)
    cover = cv2.warpPerspective(np.full(tile.shape, 1.0, np.float32), h, size, flags=cv2.INTER_LINEAR, borderValue=0)
    small = np.asarray(cv2.resize(warped, (w, hgt), interpolation=cv2.INTER_AREA), dtype=np.float32)
    alpha = np.asarray(cv2.resize(cover, (w, hgt), interpolation=cv2.INTER_AREA), dtype=np.float32)
    roi = out[y0:y1, x0:x1].astype(np.float32)
    out[y0:y1, x0:x1] = np.clip(np.round(roi * (1.0 - alpha[..., None]) + small[..., None]), 0, 255).astype(np.uint8)
    return out
