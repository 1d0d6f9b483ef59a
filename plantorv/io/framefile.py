"""Assemble an RGB-D frame from image files and a rig, checking sizes against the rig."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydantic import ValidationError

from plantorv.errors import InputError
from plantorv.io.images import read_depth, read_rgb
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig


def make_frame(rgb: np.ndarray, depth: np.ndarray, rig: RGBDRig, name: str = "frame",
               rgb_source: str = "rgb", depth_source: str = "depth") -> RGBDFrame:
    """Build a frame; a size or dtype mismatch names the offending image."""
    try:
        return RGBDFrame(rig=rig, rgb=rgb, depth=depth, name=name)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = err.get("loc", ())
        msg = str(err.get("msg", "invalid")).removeprefix("Value error, ")
        source = rgb_source if loc and loc[0] == "rgb" else depth_source
        if not loc and msg.startswith("colour"):
            source = rgb_source
        raise InputError(msg, source=source) from exc


def load_frame(rgb_path: str | Path, depth_path: str | Path, rig: RGBDRig) -> RGBDFrame:
    rgb = read_rgb(rgb_path)
    depth = read_depth(depth_path)
    return make_frame(rgb, depth, rig, name=Path(rgb_path).stem, rgb_source=str(rgb_path), depth_source=str(depth_path))
