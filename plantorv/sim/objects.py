"""Objects of the synthetic world: value types, the colour palette and 2-D footprint geometry.

Frame: the robot base frame, z up, the table top at z = 0. An object's pose is (x, y, yaw) of its
footprint centre plus ``z``, the height of its bottom face, which follows from what it rests on.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, field_validator

from plantorv.geometry.footprint import TRAY_WALL_M, Footprint
from plantorv.model.base import Frozen, Vec3
from plantorv.model.transform import Transform

Kind = Literal["block", "tray", "cylinder", "box"]
Shape = Literal["box", "tray", "cylinder"]

# Albedo (linear 0–1) per colour name. Hues are far apart so a colour namer can tell them apart under
# Lambertian shading; "black" is dark enough to trigger the depth sensor's no-return effect.
PALETTE: dict[str, Vec3] = {
    "red": (0.80, 0.10, 0.10),
    "orange": (0.95, 0.45, 0.05),
    "yellow": (0.92, 0.82, 0.10),
    "green": (0.12, 0.60, 0.18),
    "blue": (0.10, 0.25, 0.80),
    "purple": (0.50, 0.15, 0.65),
    "pink": (0.95, 0.50, 0.70),
    "brown": (0.40, 0.22, 0.10),
    "white": (0.92, 0.92, 0.90),
    "grey": (0.50, 0.50, 0.52),
    "black": (0.04, 0.04, 0.045),
}



class SimObject(Frozen):
    """One rigid object. ``size_m`` is (x, y, z) extent in its own frame; a cylinder has x = y = diameter."""

    id: str = Field(min_length=1)
    name: str  # the object's tag, e.g. "Blue tray" or "red block"
    kind: Kind
    color: str
    rgb: Vec3  # albedo, 0–1
    size_m: Vec3
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0  # radians about base z
    z: float = 0.0  # bottom face height (derived from the support)
    support: str = "table"  # "table" or the id of the object it rests on
    wall_m: float = TRAY_WALL_M  # trays only

    @field_validator("size_m")
    @classmethod
    def _positive(cls, v: Vec3) -> Vec3:
        if not all(math.isfinite(s) and s > 0 for s in v):
            raise ValueError(f"object size must be positive, got {list(v)}")
        return v

    @field_validator("rgb")
    @classmethod
    def _albedo(cls, v: Vec3) -> Vec3:
        if not all(0.0 <= c <= 1.0 for c in v):
            raise ValueError(f"albedo components must be in [0, 1], got {list(v)}")
        return v

    @property
    def shape(self) -> Shape:
        return "tray" if self.kind == "tray" else "cylinder" if self.kind == "cylinder" else "box"

    @property
    def height(self) -> float:
        return self.size_m[2]

    @property
    def top_z(self) -> float:
        """Height of the highest point of the object."""
        return self.z + self.size_m[2]

    @property
    def surface_z(self) -> float:
        """Height at which something put on this object rests (a tray: its floor)."""
        return self.z + self.wall_m if self.kind == "tray" else self.top_z

    @property
    def radius(self) -> float:
        return 0.5 * self.size_m[0]

    def top_center(self) -> np.ndarray:
        """Grasp/place point: centre of the top face (a tray: of its floor), base frame."""
        return np.array([self.x, self.y, self.surface_z])

    def pose(self) -> Transform:
        """T_base_object: origin at the centre of the bottom face, z up."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return Transform.from_rt(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([self.x, self.y, self.z]))

    def footprint(self) -> Footprint:
        return Footprint.of(self)

    def aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned box (min corner, max corner) in the base frame."""
        if self.shape == "cylinder":
            half = np.array([self.radius, self.radius])
        else:
            c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
            hx, hy = 0.5 * self.size_m[0], 0.5 * self.size_m[1]
            half = np.array([c * hx + s * hy, s * hx + c * hy])
        lo = np.array([self.x - half[0], self.y - half[1], self.z])
        hi = np.array([self.x + half[0], self.y + half[1], self.top_z])
        return lo, hi
