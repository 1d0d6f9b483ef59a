"""What stands on the table: masks off the table's extent, and masks that float, are not objects.

* **Off the table**: most of a mask's points project outside the table's extent (the prism of
  :mod:`plantorv.perception.table`) or lie below the table: the floor, a chair, a shelf, a wall behind
  the table's edge.
* **Floating**: an object rests on the table or on another object. A mask whose lowest points (a low
  percentile of its heights) are well above the table, and that touches no mask which is itself supported,
  hangs in the air: a lamp, a shelf board over the table, a hand or the robot's gripper in view. An
  object partly hidden behind another touches its occluder, so it counts as supported through it.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np


def off_table_share(mask: np.ndarray, over_table: np.ndarray, heights_m: np.ndarray, below_m: float = 0.02
                    ) -> float:
    """Share of the mask's valid points that are not over the table, or lie more than ``below_m`` under
    its plane (the floor seen past its edge); 0 for a mask without depth."""
    valid = mask & np.isfinite(heights_m)
    n = int(valid.sum())
    if n == 0:
        return 0.0
    on = valid & over_table & (heights_m > -below_m)
    return 1.0 - float(on.sum()) / n


def unsupported(masks: Sequence[np.ndarray], heights_m: np.ndarray, max_lift_m: float,
                contact_px: int | None = None) -> list[tuple[int, float]]:
    """Indices of the masks that float, with their lift (m): the 2nd percentile of their heights is above
    ``max_lift_m`` and no chain of touching masks (within ``contact_px``, by default a 320th of the image
    width: the band of flying pixels between an object and its occluder) links them to a grounded one.
    Masks without depth count as grounded (nothing says they float)."""
    n = len(masks)
    if contact_px is None:
        contact_px = max(2, round(heights_m.shape[1] / 320))
    lift = np.zeros(n)
    for i, m in enumerate(masks):
        hv = heights_m[m]
        hv = hv[np.isfinite(hv)]
        lift[i] = float(np.percentile(hv, 2)) if hv.size >= 10 else 0.0
    grounded = lift <= max_lift_m
    if grounded.all():
        return []
    k = np.ones((2 * contact_px + 1, 2 * contact_px + 1), np.uint8)
    grown = [cv2.dilate(m.astype(np.uint8), k).astype(bool) for m in masks]
    touch = np.zeros((n, n), dtype=bool)
    for i in range(n):
        for j in range(i + 1, n):
            if (grown[i] & masks[j]).any():
                touch[i, j] = touch[j, i] = True
    frontier = [int(i) for i in np.flatnonzero(grounded)]
    while frontier:
        u = frontier.pop()
        for v in np.flatnonzero(touch[u] & ~grounded):
            grounded[v] = True
            frontier.append(int(v))
    return [(int(i), float(lift[i])) for i in np.flatnonzero(~grounded)]
