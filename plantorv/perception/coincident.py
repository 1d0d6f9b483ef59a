"""One volume, one object: of two masks grounded in the same place, the less certain one is dropped.

Two solid objects cannot fill the same space. When the boxes of two grounded masks (footprint rectangle
from the surface each rests on to its top, table frame) overlap by at least :data:`MIN_VOLUME_IOU` of
their union, they are one object seen twice — typically a sliver of a background surface along a depth
edge whose mixed pixels take the depth of the object in front (a strip of a green tray hugging a stack
became a "green block" inside the stack's middle block) — and the mask with the lower confidence goes.
Stacked blocks (disjoint height ranges), a block in a tray (trays are containers, never compared) and a
small object inside a large one (low IoU) are not touched.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from plantorv.logs import get_logger
from plantorv.perception.geometry import polygon_overlap, rect_polygon
from plantorv.perception.grounding import Grounded

log = get_logger("perception")

MIN_VOLUME_IOU = 0.5


def _box(g: Grounded) -> tuple[np.ndarray, float, float, float] | None:
    """(footprint polygon, area, bottom, top) of ``g`` in the table frame, or None when not measured."""
    m = g.measure
    if m is None or g.bottom_m is None:
        return None
    top = max(m.top_m, g.bottom_m + 0.002)
    return rect_polygon(m), float(m.size_ab[0] * m.size_ab[1]), float(g.bottom_m), float(top)


def volume_iou(a: Grounded, b: Grounded) -> float:
    """IoU of the two grounded boxes (0 when either is not measured)."""
    ba, bb = _box(a), _box(b)
    if ba is None or bb is None or ba[1] <= 0 or bb[1] <= 0:
        return 0.0
    dz = min(ba[3], bb[3]) - max(ba[2], bb[2])
    if dz <= 0:
        return 0.0
    inter = polygon_overlap(ba[0], bb[0]) * ba[1] * dz
    va, vb = ba[1] * (ba[3] - ba[2]), bb[1] * (bb[3] - bb[2])
    return float(inter / max(va + vb - inter, 1e-12))


def coincident(grounded: Sequence[Grounded], confidence: Sequence[float], containers: Sequence[bool]) -> list[int]:
    """Indices to keep: every mask but the less confident of each pair whose boxes coincide (containers,
    i.e. trays, are kept and never compared). Ties keep the earlier mask."""
    order = sorted(range(len(grounded)), key=lambda i: (-confidence[i], i))
    kept: list[int] = []
    for i in order:
        if not containers[i]:
            twin = next((k for k in kept if not containers[k] and volume_iou(grounded[i], grounded[k]) >= MIN_VOLUME_IOU), None)
            if twin is not None:
                log.info("mask %d dropped: its box coincides with mask %d's (confidence %.2f < %.2f)", i, twin,
                         confidence[i], confidence[twin])
                continue
        kept.append(i)
    return sorted(kept)
