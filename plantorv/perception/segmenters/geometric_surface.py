"""Surface segments of the ``geometric`` segmenter, the specks too small to be objects, and thin faces cut from theirs.

The surface segments are the candidates cut by depth jumps and surface edges (flying pixels, concave
creases) alone, not by colour: print and texture cut a real object into many colour pieces, but its
surface is one (:mod:`geometric_reconcile` uses them to merge the pieces).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

from plantorv.perception.geometry import footprint_rect
from plantorv.perception.segmenters.geometric_chroma import chroma_distance
from plantorv.perception.segmenters.geometric_pieces import assign_nearest, big_components


def surface_segments(cand: np.ndarray, core: np.ndarray, fragment: int) -> np.ndarray:
    """Connected pieces of ``core`` (candidates minus surface discontinuities), fragments dropped, then
    every candidate pixel joins the nearest piece of its own connected candidate region."""
    return assign_nearest(big_components(core, fragment), cand)


def absorb_specks(labels: np.ndarray, depth: np.ndarray, fx: float, min_area_m2: float,
                  alone_area_m2: float) -> np.ndarray:
    """Labels whose visible surface (pixels × (z/fx)² at their median depth) is too small to be an object
    of their own: one under ``min_area_m2`` joins the label it touches most (within the band of flying
    pixels between touching objects, a 320th of the image width): a sliver left at an object's edge; one
    touching nothing vanishes unless it shows ``alone_area_m2`` (a speck of smeared depth at the table's
    far edge; an isolated object is seen whole, so a 3 cm block shows more)."""
    n = int(labels.max()) + 1
    if n <= 1:
        return labels
    lut = np.arange(n, dtype=np.int32)
    slices = ndimage.find_objects(labels)
    area = np.zeros(n)
    for k, sl in enumerate(slices, start=1):
        if sl is None:
            continue
        m = labels[sl] == k
        z = depth[sl][m]
        z = z[np.isfinite(z)]
        zc = float(np.median(z)) if z.size else float(np.nanmedian(depth)) if np.isfinite(depth).any() else 1.0
        area[k] = float(m.sum()) * (zc / fx) ** 2
    small = [k for k in range(1, n) if slices[k - 1] is not None and area[k] < alone_area_m2]
    if not small:
        return labels
    is_small = np.zeros(n, dtype=bool)
    is_small[[k for k in small if area[k] < min_area_m2]] = True
    reach = max(2, round(labels.shape[1] / 320))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    hh, ww = labels.shape
    for k in small:
        sl = slices[k - 1]
        assert sl is not None
        y0, y1 = max(0, sl[0].start - reach), min(hh, sl[0].stop + reach)
        x0, x1 = max(0, sl[1].start - reach), min(ww, sl[1].stop + reach)
        win = labels[y0:y1, x0:x1]
        ring = (cv2.dilate((win == k).astype(np.uint8), disk) > 0) & (win != k) & (win > 0)
        near = win[ring]
        if near.size:
            if is_small[k]:
                near = near[~is_small[near]]
                lut[k] = int(np.bincount(near).argmax()) if near.size else 0
        else:
            lut[k] = 0
    return lut[labels]


def absorb_faces(labels: np.ndarray, h: np.ndarray, ab: np.ndarray, feat: np.ndarray, kinds: dict[int, str],
                 same_color: float, thin_m: float = 0.015, reach_m: float = 0.012) -> np.ndarray:
    """A thin label (its points' rectangle under ``thin_m`` across) touching a label of its colour, its
    points within ``reach_m`` of that one's rectangle and no higher than its top, is a face of it: a dark
    block's side, cut from its top where the sensor lost the edge between them, would otherwise be a
    'block' 1 cm thick standing against it."""
    n = int(labels.max()) + 1
    if n <= 2:
        return labels
    slices = ndimage.find_objects(labels)
    rect: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray, float]] = {}
    colour: dict[int, np.ndarray] = {}
    for k, sl in enumerate(slices, start=1):
        if sl is None or kinds.get(k) == "tray":
            continue
        m = (labels[sl] == k) & np.isfinite(h[sl]) & np.isfinite(ab[sl]).all(axis=-1)
        if int(m.sum()) < 5:
            continue
        centre, sides, ang, _ = footprint_rect(ab[sl][m])
        t = np.radians(ang)
        axes = np.array([[np.cos(t), np.sin(t)], [-np.sin(t), np.cos(t)]], np.float32)
        rect[k] = (np.array(centre, np.float32), axes, np.array(sides, np.float32) / 2.0, float(np.percentile(h[sl][m], 95)))
        colour[k] = np.median(feat[sl][labels[sl] == k], axis=0)
    lut = np.arange(n, dtype=np.int32)
    disk = np.ones((3, 3), np.uint8)
    for k, (_, _, half, top) in rect.items():
        if 2.0 * float(half.min()) >= thin_m:
            continue
        sl = slices[k - 1]
        assert sl is not None
        y0, y1 = max(0, sl[0].start - 2), sl[0].stop + 2
        x0, x1 = max(0, sl[1].start - 2), sl[1].stop + 2
        win = labels[y0:y1, x0:x1]
        ring = (cv2.dilate((win == k).astype(np.uint8), disk) > 0) & (win != k) & (win > 0)
        m = (labels[sl] == k) & np.isfinite(ab[sl]).all(axis=-1)
        pts = ab[sl][m]
        for j in np.unique(win[ring]):
            j = int(j)
            if j not in rect or float(chroma_distance(colour[k], colour[j])) >= same_color:
                continue
            cj, axj, halfj, topj = rect[j]
            if 2.0 * float(halfj.min()) < thin_m or top > topj + 0.005:
                continue
            uv = np.abs((pts - cj) @ axj.T)
            if float(np.mean((uv <= halfj + reach_m).all(axis=1))) > 0.9:
                lut[k] = j
                break
    return lut[labels] if (lut != np.arange(n)).any() else labels
