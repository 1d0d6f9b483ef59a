"""Is a calibration plausible? A marker pose is blind to a wrong ``--marker-size``: every distance scales
with it and the reprojection residual stays as small, so ``calibrate`` checks what it can (issue #15):

* the dataset's own ``aruco.yaml`` (beside the image or up to two folders up) gives the marker side;
* a depth image of the same view measures the marker's distance, which a wrong side scales;
* the pose: a camera more than :data:`MAX_CAMERA_RANGE_M` from the base, below the table or looking up
  is no UR3 rig.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import yaml

from plantorv.model.transform import Transform

DATASET_MARKER_FILE = "aruco.yaml"
SIZE_TOLERANCE = 0.05  # a side 5 % off moves the camera 5 % of its distance (~5 cm at 1 m)
MAX_CAMERA_RANGE_M = 2.0  # a camera that sees the UR3's 0.5 m reach sits well inside this
MIN_CAMERA_HEIGHT_M = 0.05
MAX_RESIDUAL_PX = 1.5


@dataclass(frozen=True, slots=True)
class DatasetMarkers:
    path: Path
    side_m: float | None
    T_base_base_marker: Transform | None  # noqa: N815


def dataset_markers(image: Path) -> DatasetMarkers | None:
    """The ``aruco.yaml`` of the dataset an image belongs to, if there is one."""
    for folder in list(image.resolve().parents)[:3]:
        p = folder / DATASET_MARKER_FILE
        if not p.is_file():
            continue
        try:
            data = yaml.safe_load(p.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError):
            return None
        if not isinstance(data, dict):
            return None
        side = data.get("marker_side_m")
        pose = data.get("T_base_base_marker")
        t = None
        if isinstance(pose, dict):
            try:
                t = Transform(rotation=pose["rotation"], translation_m=pose["translation_m"])
            except (KeyError, ValueError, TypeError):
                t = None
        return DatasetMarkers(p, float(side) if isinstance(side, int | float) else None, t)
    return None


def depth_implied_side(corners_px: np.ndarray, T_camera_marker: Transform, side_m: float,  # noqa: N803
                       depth_m: np.ndarray) -> float | None:
    """The marker side that would make the pose's distance agree with the depth inside the marker (depth
    registered into the colour image, metres; None when too few valid pixels)."""
    mask = np.zeros(depth_m.shape[:2], np.uint8)
    cv2.fillConvexPoly(mask, np.round(corners_px).astype(np.int32), 1)
    vals = depth_m[(mask > 0) & np.isfinite(depth_m) & (depth_m > 0)]
    z_pose = float(T_camera_marker.t[2])
    if vals.size < 20 or z_pose <= 0:
        return None
    return side_m * float(np.median(vals)) / z_pose


def size_warnings(side_m: float, dataset: DatasetMarkers | None, implied: float | None) -> list[str]:
    out = []
    if dataset is not None and dataset.side_m and abs(side_m / dataset.side_m - 1) > SIZE_TOLERANCE:
        out.append(f"--marker-size {side_m:g} m differs from the {dataset.side_m:g} m of {dataset.path}; "
                   f"every distance of the result scales by {side_m / dataset.side_m:.2f}")
    if implied is not None and abs(side_m / implied - 1) > SIZE_TOLERANCE:
        out.append(f"the depth image puts the marker {implied / side_m:.2f}x as far as a {side_m:g} m marker "
                   f"would be: its side looks like {implied:.3f} m; measure it and pass --marker-size")
    return out


def pose_warnings(T_base_camera: Transform, residual_px: float | None = None) -> list[str]:  # noqa: N803
    """What makes ``T_base_camera`` implausible for a camera watching a UR3's table."""
    t = T_base_camera.t
    out = []
    if float(np.linalg.norm(t)) > MAX_CAMERA_RANGE_M:
        out.append(f"the camera is {float(np.linalg.norm(t)):.2f} m from the robot base (more than "
                   f"{MAX_CAMERA_RANGE_M:g} m); check --marker-size and --marker-offset")
    if float(t[2]) < MIN_CAMERA_HEIGHT_M:
        out.append(f"the camera is {float(t[2]):+.2f} m above the base, at or below the table; check "
                   "--marker-offset (the marker lies flat, face up) and the marker id")
    if float(T_base_camera.R[2, 2]) > 0.0:
        out.append("the camera looks upwards in the base frame; check --marker-offset's yaw and the marker id")
    if residual_px is not None and residual_px > MAX_RESIDUAL_PX:
        out.append(f"the reprojection residual is {residual_px:.2f} px (over {MAX_RESIDUAL_PX:g}); "
                   "the rig's intrinsics may not be this camera's, or the marker is blurred")
    return out
