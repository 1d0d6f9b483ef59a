"""The robot's keep-out: the arm is not an object, wherever it stands in the picture.

With ``T_base_camera`` known, every point is placed in the robot's base frame. Points inside the base's
cylinder (``base_radius_m`` round the base's z axis, up to ``base_height_m``) belong to the robot, and,
when the robot backend reports its joint angles, so do points within ``link_radius_m`` of a link of the
arm (capsules between consecutive joint origins of :mod:`plantorv.geometry.ur3`) or of the gripper
(``tool_length_m`` along the flange's z axis, ``tool_radius_m`` round it). Those pixels can be no
object's: the pipeline removes them from the table's prism before segmenting, so an arm reaching into
the scene neither becomes objects nor joins the object it touches.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plantorv.geometry.ur3 import joint_frames
from plantorv.model.transform import Transform


@dataclass(frozen=True, slots=True)
class KeepOut:
    base_radius_m: float = 0.08  # the UR3 base is a 64 mm cylinder; plus noise and mixed pixels
    base_height_m: float = 0.25
    link_radius_m: float = 0.06  # UR3 links are 45–60 mm across: their axis plus this is the arm
    tool_length_m: float = 0.20  # flange to fingertips of the Robotiq 2F-85, plus margin
    tool_radius_m: float = 0.07
    joints_rad: tuple[float, ...] | None = None  # the arm's current joint angles, when the robot gives them

    def __post_init__(self) -> None:
        if self.joints_rad is not None and len(self.joints_rad) != 6:
            raise ValueError(f"the UR3 keep-out needs 6 joint angles, got {len(self.joints_rad)}")


def _near_segment(p: np.ndarray, a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """(N,) bool: points ``p`` (N, 3) within ``radius`` of the segment a–b."""
    ab = b - a
    denom = float(ab @ ab)
    t = np.clip(((p - a) @ ab) / denom, 0.0, 1.0) if denom > 1e-12 else np.zeros(p.shape[0])
    d = p - (a + t[:, None] * ab)
    return np.asarray(np.einsum("ij,ij->i", d, d) < radius * radius)


def keepout_pixels(points_camera: np.ndarray, t_base_camera: Transform | None, keepout: KeepOut | None
                   ) -> np.ndarray | None:
    """(H, W) bool: pixels whose point is the robot's (see the module docstring); None when the rig does
    not know where the robot is or no keep-out is asked for."""
    if t_base_camera is None or keepout is None:
        return None
    shape = points_camera.shape[:2]
    flat = points_camera.reshape(-1, 3)
    ok = np.isfinite(flat).all(axis=1)
    r = np.asarray(t_base_camera.rotation, dtype=np.float64)
    t = np.asarray(t_base_camera.translation_m, dtype=np.float64)
    p = flat[ok].astype(np.float64) @ r.T + t
    hit = (np.hypot(p[:, 0], p[:, 1]) < keepout.base_radius_m) & (p[:, 2] < keepout.base_height_m)
    if keepout.joints_rad is not None:
        frames = joint_frames(keepout.joints_rad)
        origins = [f[:3, 3] for f in frames]
        for a, b in zip(origins[:-1], origins[1:], strict=True):
            hit |= _near_segment(p, a, b, keepout.link_radius_m)
        flange = frames[-1]
        tip = flange[:3, 3] + flange[:3, 2] * keepout.tool_length_m
        hit |= _near_segment(p, flange[:3, 3], tip, keepout.tool_radius_m)
    out = np.zeros(flat.shape[0], dtype=bool)
    out[ok] = hit
    return out.reshape(shape)
