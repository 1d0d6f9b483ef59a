"""An object's outline on its support (a rotated rectangle or a circle) and the tray wall it assumes: the
shared 2-D geometry of the simulator, knowledge's room checks and execution's clearances."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

TRAY_WALL_M = 0.005  # wall and floor thickness of a tray


class Footprint:
    """The object's outline on its support: a rotated rectangle or a circle."""

    __slots__ = ("circle", "cx", "cy", "hx", "hy", "yaw")

    def __init__(self, cx: float, cy: float, hx: float, hy: float, yaw: float, circle: bool) -> None:
        self.cx, self.cy, self.hx, self.hy, self.yaw, self.circle = cx, cy, hx, hy, yaw, circle

    @classmethod
    def of(cls, o: Any) -> Footprint:
        if o.shape == "cylinder":
            return cls(o.x, o.y, o.radius, o.radius, 0.0, True)
        return cls(o.x, o.y, 0.5 * o.size_m[0], 0.5 * o.size_m[1], o.yaw, False)

    def shrunk(self, margin: float) -> Footprint:
        return Footprint(self.cx, self.cy, self.hx - margin, self.hy - margin, self.yaw, self.circle)

    def _axes(self) -> tuple[np.ndarray, np.ndarray]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([c, s]), np.array([-s, c])

    def corners(self) -> np.ndarray:
        ax, ay = self._axes()
        ctr = np.array([self.cx, self.cy])
        return np.array([ctr + sx * self.hx * ax + sy * self.hy * ay for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])

    def to_local(self, px: float, py: float) -> tuple[float, float]:
        ax, ay = self._axes()
        d = np.array([px - self.cx, py - self.cy])
        return float(d @ ax), float(d @ ay)

    def contains_point(self, px: float, py: float, tol: float = 0.0) -> bool:
        if self.circle:
            return math.hypot(px - self.cx, py - self.cy) <= self.hx + tol
        lx, ly = self.to_local(px, py)
        return abs(lx) <= self.hx + tol and abs(ly) <= self.hy + tol

    def contains(self, other: Footprint, tol: float = 1e-9) -> bool:
        """True when ``other`` lies entirely inside this outline."""
        if self.circle:
            if other.circle:
                return math.hypot(other.cx - self.cx, other.cy - self.cy) + other.hx <= self.hx + tol
            return all(self.contains_point(float(x), float(y), tol) for x, y in other.corners())
        if other.circle:
            lx, ly = self.to_local(other.cx, other.cy)
            return abs(lx) + other.hx <= self.hx + tol and abs(ly) + other.hx <= self.hy + tol
        return all(self.contains_point(float(x), float(y), tol) for x, y in other.corners())

    def overlaps(self, other: Footprint, clearance: float = 0.0) -> bool:
        """True when the outlines come closer than ``clearance`` (touching at 0 does not count)."""
        if self.circle and other.circle:
            return math.hypot(self.cx - other.cx, self.cy - other.cy) < self.hx + other.hx + clearance - 1e-9
        if self.circle or other.circle:
            rect, circ = (other, self) if self.circle else (self, other)
            lx, ly = rect.to_local(circ.cx, circ.cy)
            dx = max(abs(lx) - rect.hx, 0.0)
            dy = max(abs(ly) - rect.hy, 0.0)
            return math.hypot(dx, dy) < circ.hx + clearance - 1e-9
        # Separating axis theorem on the four edge normals of two rectangles.
        pa, pb = self.corners(), other.corners()
        for axis in (*self._axes(), *other._axes()):
            a, b = pa @ axis, pb @ axis
            if a.max() + clearance <= b.min() + 1e-9 or b.max() + clearance <= a.min() + 1e-9:
                return False
        return True
