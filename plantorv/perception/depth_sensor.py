"""``sensor``: the default depth source — the frame's own depth, registered into the colour image."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from plantorv.model.frame import RGBDFrame
from plantorv.perception.base import BackendOptions
from plantorv.perception.registration import register_frame


class SensorDepth:
    """Registration (:mod:`plantorv.perception.registration`) of the frame's depth image."""

    name: ClassVar[str] = "sensor"

    def __init__(self, options: BackendOptions | None = None, **_: Any) -> None:
        self.options = options

    @classmethod
    def check_available(cls) -> str | None:
        return None

    def setup(self) -> None:
        pass

    def close(self) -> None:
        pass

    def depth(self, frame: RGBDFrame) -> np.ndarray:
        return register_frame(frame).depth_m
