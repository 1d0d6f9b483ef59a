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

from plantorv.perception.segmenters.geometric_chroma import chromaticity

_BINS = (12, 12, 8)
_LOG_S = (np.log(0.004), np.log(3.0))


@dataclass(frozen=True, slots=True)
class RefineConfig:
    fill_above: float = 0.7  # P(object | colour) needed to add a hull pixel
    trim_below: float = 0.2  # ... under which an outline pixel leaves the mask
    trim_band_frac: float = 1 / 120  # outline band, as a fraction of the image's smaller side
    ring_frac: float = 1 / 40  # table ring around the hull
    min_samples: int = 40


def _bins(feat: np.ndarray) -> np.ndarray:
    """Flat histogram bin of every (r, g, s) feature."""
    r = np.clip((feat[..., 0] * _BINS[0]).astype(np.int32), 0, _BINS[0] - 1)
    g = np.clip((feat[..., 1] * _BINS[1]).astype(np.int32), 0, _BINS[1] - 1)
    ls = (np.log(np.maximum(feat[..., 2], 1e-4)) - _LOG_S[0]) / (_LOG_S[1] - _LOG_S[0])
    s = np.clip((ls * _BINS[2]).astype(np.int32), 0, _BINS[2] - 1)
    return np.asarray((r * _BINS[1] + g) * _BINS[2] + s)


def _hist(b: np.ndarray) -> np.ndarray:
    n = _BINS[0] * _BINS[1] * _BINS[2]
    h = np.bincount(b, minlength=n).astype(np.float64)
    # Smooth over neighbouring intensity bins: shading moves a colour along the intensity axis.
    h3 = h.reshape(_BINS)
    h3 = h3 + 0.5 * (np.roll(h3, 1, axis=2) + np.roll(h3, -1, axis=2))
    h = h3.ravel()
    return h / max(float(h.sum()), 1.0)


def refine_masks(masks: list[np.ndarray], rgb: np.ndarray, table_px: np.ndarray, config: RefineConfig | None = None
                 ) -> list[np.ndarray]:
    """Fill and trim every mask from colour (see the module docstring); ``table_px``: (H, W) bool pixels
    known to be the table (points on the plane). Masks stay disjoint."""
    cfg = config or RefineConfig()
    if not masks:
        return masks
    hh, ww = rgb.shape[:2]
    bins = _bins(chromaticity(rgb))
    taken = np.zeros((hh, ww), dtype=np.int32)
    for i, m in enumerate(masks, start=1):
        taken[m] = i
    side = min(hh, ww)
    band = max(1, round(side * cfg.trim_band_frac))
    ring_px = max(3, round(side * cfg.ring_frac))
    out: list[np.ndarray] = []
    for i, m in enumerate(masks, start=1):
        ys, xs = np.nonzero(m)
        if xs.size < 3:
            out.append(m)
            continue
        pad = ring_px + 2
        y0, y1 = max(0, int(ys.min()) - pad), min(hh, int(ys.max()) + pad + 1)
        x0, x1 = max(0, int(xs.min()) - pad), min(ww, int(xs.max()) + pad + 1)
        win_m = m[y0:y1, x0:x1]
        hull = np.zeros(win_m.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(np.stack([xs - x0, ys - y0], axis=1).astype(np.int32)), 1)
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * ring_px + 1, 2 * ring_px + 1))
        ring = (cv2.dilate(hull, disk) > 0) & (hull == 0) & table_px[y0:y1, x0:x1] & (taken[y0:y1, x0:x1] == 0)
        core = cv2.erode(win_m.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
        b = bins[y0:y1, x0:x1]
        if int(ring.sum()) < cfg.min_samples or int(core.sum()) < cfg.min_samples:
            out.append(m)
            continue
        h_obj, h_tab = _hist(b[core]), _hist(b[ring])
        post = h_obj / np.maximum(h_obj + h_tab, 1e-12)
        p = post[b]
        new = win_m.copy()
        free = (hull > 0) & (taken[y0:y1, x0:x1] == 0)
        new |= free & (p > cfg.fill_above)
        inner = cv2.erode(win_m.astype(np.uint8), np.ones((2 * band + 1, 2 * band + 1), np.uint8)) > 0
        new &= ~(win_m & ~inner & (p < cfg.trim_below))
        full = m.copy()
        full[y0:y1, x0:x1] = new
        out.append(_largest_parts(full) if full.any() else m)
    return _disjoint(out)


def _largest_parts(m: np.ndarray, share: float = 0.05) -> np.ndarray:
    """The mask without the crumbs trimming left: components under ``share`` of the largest go."""
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
    if n <= 2:
        return m
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.zeros(n, dtype=bool)
    keep[1:] = areas >= share * areas.max()
    return np.asarray(keep[lab])


def _disjoint(masks: list[np.ndarray]) -> list[np.ndarray]:
    """Pixels two refined masks both claim stay with neither's newcomer: the first mask keeps them."""
    owner = np.zeros(masks[0].shape, dtype=np.int32)
    out = []
    for i, m in enumerate(masks, start=1):
        mine = m & (owner == 0)
        owner[mine] = i
        out.append(mine)
    return out
