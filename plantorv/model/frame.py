"""One RGB-D frame: colour image, raw depth image, and the rig they were taken with."""

from __future__ import annotations

import base64
from typing import Any

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, field_serializer, field_validator, model_validator

from plantorv.model.rig import RGBDRig


def _png_b64(image: np.ndarray) -> str:
    ok, buf = cv2.imencode(".png", image)
    if not ok:  # pragma: no cover - OpenCV encodes any uint8/uint16 array
        raise ValueError("image could not be PNG-encoded")
    return base64.b64encode(buf.tobytes()).decode("ascii")


def _from_png_b64(text: str) -> np.ndarray:
    data = np.frombuffer(base64.b64decode(text), dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ValueError("embedded image is not a PNG")
    return np.asarray(img)


class RGBDFrame(BaseModel):
    """``rgb``: (H, W, 3) uint8 in RGB order at the colour size. ``depth``: (h, w) raw depth in rig
    depth units (uint16, or float with NaN/0 = invalid) at the depth-camera size, or at the colour
    size when the rig is registered. ``name`` identifies the frame (file stem, synthetic scene name).
    """

    model_config = ConfigDict(frozen=True, arbitrary_types_allowed=True, extra="forbid")

    rig: RGBDRig
    rgb: np.ndarray
    depth: np.ndarray
    name: str = "frame"

    @field_validator("rgb", mode="before")
    @classmethod
    def _rgb_array(cls, v: Any) -> np.ndarray:
        a = _from_png_b64(v)[..., ::-1] if isinstance(v, str) else np.asarray(v)
        if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
            raise ValueError(f"colour image must be HxWx3 uint8, got shape {a.shape} dtype {a.dtype}")
        return np.ascontiguousarray(a)

    @field_validator("depth", mode="before")
    @classmethod
    def _depth_array(cls, v: Any) -> np.ndarray:
        a = _from_png_b64(v) if isinstance(v, str) else np.asarray(v)
        if a.ndim != 2:
            raise ValueError(f"depth image must be single-channel, got shape {a.shape}")
        if a.dtype not in (np.uint16, np.float32, np.float64):
            raise ValueError(f"depth must be uint16 (depth units) or float, got {a.dtype}")
        return a

    @model_validator(mode="after")
    def _sizes_match_rig(self) -> RGBDFrame:
        c = self.rig.color
        if self.rgb.shape[:2] != (c.height, c.width):
            raise ValueError(
                f"colour image is {self.rgb.shape[1]}x{self.rgb.shape[0]} but the rig's colour camera is "
                f"{c.width}x{c.height}"
            )
        d = self.rig.depth_camera
        if self.depth.shape != (d.height, d.width):
            if self.depth.shape == (c.height, c.width):
                return self  # depth already registered to colour: registration is skipped
            raise ValueError(
                f"depth image is {self.depth.shape[1]}x{self.depth.shape[0]} but the rig's depth camera is "
                f"{d.width}x{d.height} (and colour {c.width}x{c.height})"
            )
        return self

    @property
    def depth_registered(self) -> bool:
        """True when the depth image is already in the colour image."""
        c = self.rig.color
        return self.rig.registered or self.depth.shape == (c.height, c.width)

    def depth_m(self) -> np.ndarray:
        """Raw depth as float32 metres, invalid (0, negative, non-finite) as NaN."""
        d = self.depth.astype(np.float32) * np.float32(self.rig.depth_unit_m)
        d[~(d > 0)] = np.nan
        return d

    @field_serializer("rgb")
    def _ser_rgb(self, v: np.ndarray) -> str:
        return _png_b64(np.ascontiguousarray(v[..., ::-1]))

    @field_serializer("depth")
    def _ser_depth(self, v: np.ndarray) -> str:
        if v.dtype == np.uint16:
            return _png_b64(v)
        # Float depth goes through uint16 depth units; NaN becomes 0 (invalid), as on disk.
        scaled = np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0)
        return _png_b64(np.clip(np.rint(scaled), 0, 65535).astype(np.uint16))
