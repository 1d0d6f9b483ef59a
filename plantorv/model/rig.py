"""An RGB-D rig: a colour camera, optionally a separate depth camera and the extrinsic between them."""

from __future__ import annotations

import math

from pydantic import field_validator, model_validator

from plantorv.model.base import Frozen
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.transform import Transform


class RGBDRig(Frozen):
    """Colour camera + depth camera.

    ``T_color_depth`` maps depth-camera points into the colour-camera frame (``p_color = R p_depth + t``).
    A rig whose depth is already registered to colour has ``depth = None``: depth images then have the
    colour size and share its intrinsics. ``T_base_camera`` places the colour camera in the robot base frame.
    """

    name: str = "rig"
    color: CameraIntrinsics
    depth: CameraIntrinsics | None = None
    T_color_depth: Transform | None = None  # noqa: N815 - frame naming
    depth_unit_m: float = 0.001
    T_base_camera: Transform | None = None  # noqa: N815

    @field_validator("depth_unit_m")
    @classmethod
    def _unit(cls, v: float) -> float:
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"depth unit must be a positive number of metres, got {v}")
        return v

    @model_validator(mode="after")
    def _depth_needs_extrinsic(self) -> RGBDRig:
        if self.depth is not None and self.T_color_depth is None:
            raise ValueError("a separate depth camera needs depth_to_color (the depth→colour extrinsic)")
        return self

    @property
    def registered(self) -> bool:
        """True when depth images are already in the colour image (same size, same intrinsics)."""
        return self.depth is None

    @property
    def depth_camera(self) -> CameraIntrinsics:
        """The camera whose image the raw depth frame is in."""
        return self.depth if self.depth is not None else self.color

    @property
    def extrinsic(self) -> Transform:
        return self.T_color_depth if self.T_color_depth is not None else Transform.identity()

    def registered_view(self) -> RGBDRig:
        """This rig as seen after registration: depth in the colour image."""
        return self.model_copy(update={"depth": None, "T_color_depth": None})

    def with_base(self, T_base_camera: Transform | None) -> RGBDRig:  # noqa: N803
        return self.model_copy(update={"T_base_camera": T_base_camera})
