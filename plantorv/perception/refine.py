"""Mask outlines from colour where the depth cannot tell: what real sensors miss, and what they smear.

Depth finds the objects; at their outlines it is the weaker cue. A bowl's inside lies within millimetres
of the table, a shiny lid or dark plastic returns no depth, and a stereo sensor smears the foreground's
depth a few pixels onto the table behind it. The colour image has none of these faults. For every mask,
two colour models are built as histograms of (r, g) chromaticity and log intensity (the features of
:mod:`plantorv.perception.segmenters.geometric_chroma`): the object's own pixels, and the table seen
around it. Then

* **filled**: pixels inside the mask's convex hull (the object's outline) that belong to no other mask
  and look like the object rather than the table join it — the bowl's floor, the lid without depth;
* **trimmed**: pixels in a band along the mask's outline that look like the table rather than the
  object leave it — depth smeared past the object's edge.

The posterior is P(object | colour) = H_obj / (H_obj + H_table) with both histograms normalised, so a
colour the two share (a white bowl on a white table) stays undecided and nothing changes there.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from plantorv.model.camera import CameraIntrinsics
from plantorv.perception.segmenters.geometric_chroma import chromaticity, color_bins

_BINS = (12, 12, 8)


@dataclass(frozen=True, slots=True)
class RefineConfig:
    fill_above: float = 0.7  # P(object | colour) needed to add a hull pixel
    trim_below: float = 0.2  # ... under which an outline pixel leaves the mask
    trim_band_frac: float = 1 / 120  # outline band, as a fraction of the image's smaller side
    ring_frac: float = 1 / 40  # table ring around the hull
    min_samples: int = 40


def _hist(b: np.ndarray) -> np.ndarray:
    n = _BINS[0] * _BINS[1] * _BINS[2]
    h = np.bincount(b, minlength=n).astype(np.float64)
    # Smooth over neighbouring intensity bins: shading moves a colour along the intensity axis.
    h3 = h.reshape(_BINS)
    h3 = h3 + 0.5 * (np.roll(h3, 1, axis=2) + np.roll(h3, -1, axis=2))
    h = h3.ravel()
    return h / max(float(h.sum()), 1.0)


def outlines(masks: list[np.ndarray], points: np.ndarray, heights_m: np.ndarray, normal: np.ndarray,
             camera: CameraIntrinsics, max_lift_m: float = 0.06, max_points: int = 4000) -> list[np.ndarray]:
    """Each object's outline: the convex hull (as a (H, W) bool mask) of its pixels and of where its
    points meet the table (each dropped onto the plane and projected back into the image). Depth finds
    an object only a centimetre or so above the table; the outline reaches down to the table, where the
    lower part of a can or of a bowl's wall still is. A mask whose lowest points are more than
    ``max_lift_m`` above the table does not stand on it, and keeps its own hull."""
    hh, ww = heights_m.shape
    n = np.asarray(normal, dtype=np.float32)
    out: list[np.ndarray] = []
    for m in masks:
        ys, xs = np.nonzero(m)
        pix = [np.stack([xs, ys], axis=1)]
        hv = heights_m[ys, xs]
        sel = np.isfinite(hv)
        if sel.sum() >= 10 and float(np.percentile(hv[sel], 2)) <= max_lift_m:
            idx = np.flatnonzero(sel)
            idx = idx[:: max(1, idx.size // max_points)]
            foot = points[ys[idx], xs[idx]] - heights_m[ys[idx], xs[idx], None] * n
            uv = camera.project(foot)
            uv = uv[np.isfinite(uv).all(axis=1)]
            pix.append(np.clip(np.rint(uv), [0, 0], [ww - 1, hh - 1]))
        hull = np.zeros((hh, ww), np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(np.concatenate(pix).astype(np.int32)), 1)
        out.append(hull.astype(bool))
    return out


def refine_masks(masks: list[np.ndarray], rgb: np.ndarray, table_px: np.ndarray, config: RefineConfig | None = None,
                 feat: np.ndarray | None = None, hulls: list[np.ndarray] | None = None) -> list[np.ndarray]:
    """Fill and trim every mask from colour (see the module docstring); ``table_px``: (H, W) bool pixels
    known to be the table (points on the plane); ``feat``: the image's chromaticity features when
    already computed; ``hulls``: each mask's outline (:func:`outlines`), by default its convex hull.
    Masks stay disjoint: a pixel two masks would claim stays with its first owner."""
    cfg = config or RefineConfig()
    if not masks:
        return masks
    hh, ww = rgb.shape[:2]
    bins = color_bins(feat if feat is not None else chromaticity(rgb), _BINS)
    taken = np.zeros((hh, ww), dtype=np.int32)
    for i, m in enumerate(masks, start=1):
        taken[m] = i
    boxes = ndimage.find_objects(taken, max_label=len(masks))
    if hulls is not None:  # the outline may reach beyond the mask's own box (down to the table)
        boxes = [ndimage.find_objects(hl.astype(np.uint8))[0] if hl.any() else None for hl in hulls]
    side = min(hh, ww)
    band = max(1, round(side * cfg.trim_band_frac))
    ring_px = max(3, round(side * cfg.ring_frac))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * ring_px + 1, 2 * ring_px + 1))
    inner_k = np.ones((2 * band + 1, 2 * band + 1), np.uint8)
    owner = taken.copy()
    for i, box in enumerate(boxes, start=1):
        if box is None:
            continue
        pad = ring_px + 2
        y0, y1 = max(0, box[0].start - pad), min(hh, box[0].stop + pad)
        x0, x1 = max(0, box[1].start - pad), min(ww, box[1].stop + pad)
        win_t = taken[y0:y1, x0:x1]
        win_m = win_t == i
        ys, xs = np.nonzero(win_m)
        if xs.size < 3:
            continue
        if hulls is not None:
            hull = hulls[i - 1][y0:y1, x0:x1].astype(np.uint8)
        else:
            hull = np.zeros(win_m.shape, np.uint8)
            cv2.fillConvexPoly(hull, cv2.convexHull(np.stack([xs, ys], axis=1).astype(np.int32)), 1)
        ring = (cv2.dilate(hull, disk) > 0) & (hull == 0) & table_px[y0:y1, x0:x1] & (win_t == 0)
        # The object's colours from its inside, away from the outline a stereo sensor fattens.
        inner = cv2.erode(win_m.astype(np.uint8), inner_k) > 0
        core = inner if int(inner.sum()) >= cfg.min_samples else cv2.erode(win_m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        b = bins[y0:y1, x0:x1]
        if int(ring.sum()) < cfg.min_samples or int(core.sum()) < cfg.min_samples:
            continue
        h_obj, h_tab = _hist(b[core]), _hist(b[ring])
        post = h_obj / np.maximum(h_obj + h_tab, 1e-12)
        p = post[b]
        win_o = owner[y0:y1, x0:x1]
        new = win_m | ((hull > 0) & (win_o == 0) & (p > cfg.fill_above))
        new &= ~(win_m & ~inner & (p < cfg.trim_below))
        new = _largest_parts(new) if new.any() else win_m
        win_o[win_m & ~new] = 0
        win_o[new & (win_o == 0)] = i
    return [owner == i for i in range(1, len(masks) + 1)]


def _largest_parts(m: np.ndarray, share: float = 0.05) -> np.ndarray:
    """The mask without the crumbs trimming left: components under ``share`` of the largest go."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
    if n <= 2:
        return m
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.zeros(n, dtype=bool)
    keep[1:] = areas >= share * areas.max()
    return np.asarray(keep[np.asarray(lab, dtype=np.intp)])
