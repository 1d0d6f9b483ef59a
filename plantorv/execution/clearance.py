"""Would the open fingers, or the object being put down, touch anything? Footprints with heights.

Every object in the belief is an obstacle: its footprint in the table plane (a rotated rectangle, a
circle for a cylinder) up to the height of its top. A tray is its four walls (up to the rim) and its
floor. The 2F-85's fingers are two rectangles either side of the TCP along the tool y axis, swept
over the opening they move through (closing onto an object, or opening to release it), so one check
covers the descent with the fingers open and the release.
"""

from __future__ import annotations

from plantorv.geometry.grasping import Obstacle, obstacles, pose_footprint, tray_parts  # noqa: F401
from plantorv.geometry.placing import (  # noqa: F401  (clearances and finger shapes are shared with knowledge)
    FINGER_CLEARANCE_M,
    OBJECT_CLEARANCE_M,
    Tray,
    finger_footprints,
    first_hit,
    tray_walls,
)


