"""The simulated camera: the Femto Mega calibration looking down at the workspace, and its YAML form.

The camera stands across the table from the robot, 0.85 m from the workspace centre (0.30, 0, 0) and
50° above the table, turned 12° in azimuth so the view is not symmetric (the paper's camera sees the
table from 35–60° above).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import yaml

from plantorv.errors import SimError
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform

WORKSPACE_CENTER = (0.30, 0.0, 0.0)
CAMERA_DISTANCE_M = 0.85
CAMERA_ELEVATION_DEG = 50.0
CAMERA_AZIMUTH_DEG = 12.0


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = np.array([0.0, 0.0, 1.0])) -> Transform:
    """T_base_camera of an OpenCV camera (x right, y down, z forward) at ``eye`` looking at ``target``."""
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise SimError("camera looks straight along the up vector; choose another viewpoint")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return Transform.from_rt(np.stack([x, y, z], axis=1), np.asarray(eye, float))


def camera_pose(
    distance_m: float = CAMERA_DISTANCE_M,
    elevation_deg: float = CAMERA_ELEVATION_DEG,
    azimuth_deg: float = CAMERA_AZIMUTH_DEG,
    target: tuple[float, float, float] = WORKSPACE_CENTER,
) -> Transform:
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    t = np.asarray(target, float)
    eye = t + distance_m * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return look_at(eye, t)


def default_rig(
    scale: float = 1.0,
    distance_m: float = CAMERA_DISTANCE_M,
    elevation_deg: float = CAMERA_ELEVATION_DEG,
    azimuth_deg: float = CAMERA_AZIMUTH_DEG,
) -> RGBDRig:
    """Femto Mega intrinsics (colour 1920×1080, depth 640×576) scaled by ``scale``, placed by :func:`camera_pose`."""
    from plantorv.io.rigfile import load_rig

    if not (math.isfinite(scale) and 0.05 <= scale <= 2.0):
        raise SimError(f"rig scale must be between 0.05 and 2, got {scale}")
    femto = load_rig("femto-mega")
    assert femto.depth is not None
    color: CameraIntrinsics = femto.color
    depth: CameraIntrinsics = femto.depth
    if scale != 1.0:
        color = color.scaled(round(color.width * scale), round(color.height * scale))
        depth = depth.scaled(round(depth.width * scale), round(depth.height * scale))
    name = "sim-femto" if scale == 1.0 else f"sim-femto@{scale:g}"
    return RGBDRig(
        name=name,
        color=color,
        depth=depth,
        T_color_depth=femto.T_color_depth,
        depth_unit_m=0.001,
        T_base_camera=camera_pose(distance_m, elevation_deg, azimuth_deg),
    )


def _camera_dict(c: CameraIntrinsics) -> dict[str, Any]:
    return {
        "width": c.width,
        "height": c.height,
        "fx": c.fx,
        "fy": c.fy,
        "cx": c.cx,
        "cy": c.cy,
        "distortion_model": c.distortion_model,
        "distortion": [float(x) for x in c.distortion],
    }


def _transform_dict(t: Transform) -> dict[str, Any]:
    return {"rotation": [list(row) for row in t.rotation], "translation_m": list(t.translation_m)}


def rig_to_dict(rig: RGBDRig) -> dict[str, Any]:
    """The rig in plantorv's rig YAML layout (what :func:`plantorv.io.rigfile.load_rig` reads)."""
    out: dict[str, Any] = {"name": rig.name, "color": _camera_dict(rig.color)}
    if rig.depth is not None:
        out["depth"] = {**_camera_dict(rig.depth), "unit_m": rig.depth_unit_m}
        out["depth_to_color"] = _transform_dict(rig.extrinsic)
    else:
        out["unit_m"] = rig.depth_unit_m
    if rig.T_base_camera is not None:
        out["T_base_camera"] = _transform_dict(rig.T_base_camera)
    return out


def rig_to_yaml(rig: RGBDRig) -> str:
    header = "# plantorv rig file (written by plantorv sim): p_color = R p_depth + t; T_base_camera maps camera into base.\n"
    return header + yaml.safe_dump(rig_to_dict(rig), sort_keys=False, default_flow_style=None)
