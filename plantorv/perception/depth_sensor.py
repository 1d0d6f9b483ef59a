"""``sensor``: the default depth source — the frame's own depth, registered into the colour image."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from plantorv.backend import Backend
from plantorv.model.frame import RGBDFrame
from plantorv.perception.registration import register_frame


class SensorDepth(Backend):
    """Registration (:mod:`plantorv.perception.registration`) of the frame's depth image."""

    name: ClassVar[str] = "sensor"

    def depth(self, frame: RGBDFrame) -> np.ndarray:
        return register_frame(frame).depth_m
