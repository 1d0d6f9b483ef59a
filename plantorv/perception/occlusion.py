"""Footprints cut by what stands in front: which extent of an object's measured footprint an occluder hid.

A block half behind a bottle shows only the part of its top face the bottle leaves, and its footprint is
measured short across the hidden side (varied soak seed 5219: 43 × 19 mm for a 40 × 46 mm block; the
fingers, opened across the 19 mm, came down on its top). A footprint extent is *cut* when another object
touches the mask (or all but: the flying pixels of a depth jump are in neither), stands taller than this
one's top (a lower one hides sides only, never the top face the footprint is measured on) and is nearer to
the camera where the two masks meet; the cut extent is the one the direction to the occluder leaves the
footprint rectangle through. Where our pixels along the edge have depth, they must be of our top face (an
occluder that borders only our side faces hides nothing the footprint is measured on); where they have
none (the occluder's depth shadow), it is a cut. An object resting on this one (its footprint over ours)
is no occluder: grounding already extends a support's footprint under what it carries. Grasping closes
the fingers across a cut extent only when no grasp across the other is clear.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from plantorv.perception.base import Segment
from plantorv.perception.geometry import Measure, rect_contains

OCCLUDER_ABOVE_M = 0.01  # the occluder's top stands this far above ours
NEARER_M = 0.015  # and its surface where the masks meet is this much nearer the camera
CONTACT_FRAC = 1.0 / 192.0  # masks meet along this many pixels per image width (10 at 1080p) ...
TOP_FACE_M = 0.006  # our pixels along the edge within this of our top are our top face ...
TOP_SHARE = 0.3  # ... and at least this share of them must be (else the occluder hides side faces only)
NEAR_FRAC = 5.0 / 1920.0  # ... within this many pixels: a depth jump's flying pixels are in neither mask


def _axis(m: Measure, other: Measure) -> tuple[bool, bool]:
    """(long cut, short cut): the side of ``m``'s rectangle the direction to ``other`` leaves through."""
    t = np.radians(m.angle_deg)
    dx, dy = other.center_ab[0] - m.center_ab[0], other.center_ab[1] - m.center_ab[1]
    u, v = np.cos(t) * dx + np.sin(t) * dy, -np.sin(t) * dx + np.cos(t) * dy
    along_long = abs(u) / max(m.size_ab[0] / 2.0, 1e-6) >= abs(v) / max(m.size_ab[1] / 2.0, 1e-6)
    return (bool(along_long), not along_long)


def footprint_cuts(items: Sequence[tuple[Measure | None, Segment]], depth_m: np.ndarray, heights: np.ndarray
                   ) -> list[tuple[bool, bool]]:
    """For each (measure, segment): whether its footprint's (long, short) extent was cut by an occluder.
    ``heights``: each pixel's height above the table (NaN without depth)."""
    hh, ww = depth_m.shape
    k = max(2, round(NEAR_FRAC * ww))
    kernel = np.ones((2 * k + 1, 2 * k + 1), np.uint8)
    min_contact = max(4, round(CONTACT_FRAC * ww))
    boxes = []
    for _, seg in items:
        ys, xs = np.nonzero(seg.mask)
        boxes.append((int(ys.min()), int(ys.max()) + 1, int(xs.min()), int(xs.max()) + 1) if xs.size else None)
    out: list[tuple[bool, bool]] = []
    for i, (m, seg) in enumerate(items):
        cut = [False, False]
        box = boxes[i]
        if m is None or box is None or seg.kind_hint == "tray":
            out.append((False, False))
            continue
        y0, y1 = max(0, box[0] - k), min(hh, box[1] + k)
        x0, x1 = max(0, box[2] - k), min(ww, box[3] + k)
        win = (slice(y0, y1), slice(x0, x1))
        mine = np.asarray(seg.mask, dtype=bool)[win]
        grown = cv2.dilate(mine.astype(np.uint8), kernel) > 0
        for j, (om, oseg) in enumerate(items):
            if j == i or om is None or boxes[j] is None or om.top_m < m.top_m + OCCLUDER_ABOVE_M:
                continue
            if rect_contains(m, om.center_ab, margin=0.005) or rect_contains(om, m.center_ab):
                continue  # it rests on us (or we stand in it): no occluder
            theirs = np.asarray(oseg.mask, dtype=bool)[win]
            band_theirs = grown & theirs
            if int(band_theirs.sum()) < min_contact:
                continue
            band_mine = mine & (cv2.dilate(theirs.astype(np.uint8), kernel) > 0)
            d_theirs = depth_m[win][band_theirs]
            d_mine = depth_m[win][band_mine]
            d_theirs, d_mine = d_theirs[np.isfinite(d_theirs)], d_mine[np.isfinite(d_mine)]
            if d_mine.size < 3:  # our side of the edge lies in the occluder's depth shadow: our nearer part
                own = depth_m[win][mine]
                own = own[np.isfinite(own)]
                d_mine = np.array([np.percentile(own, 10)]) if own.size >= 3 else own
            else:
                # What borders it on our side: the top face (cut) or only side faces under it (not).
                h_mine = heights[win][band_mine]
                h_mine = h_mine[np.isfinite(h_mine)]
                if h_mine.size >= 3 and float(np.mean(h_mine >= m.top_m - TOP_FACE_M)) < TOP_SHARE:
                    continue
            if d_theirs.size < 3 or d_mine.size < 1:
                continue
            if float(np.median(d_theirs)) < float(np.median(d_mine)) - NEARER_M:
                long_cut, short_cut = _axis(m, om)
                cut[0] |= long_cut
                cut[1] |= short_cut
        out.append((cut[0], cut[1]))
    return out
