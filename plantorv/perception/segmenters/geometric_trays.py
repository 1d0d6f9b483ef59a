"""Trays and rim pieces for the ``geometric`` segmenter (steps 5 and 7 of its module docstring).

A tray's floor lies within a few mm of the table, so only its rim is an object candidate; the rim encloses
the floor in the image. :func:`enclosed_regions` examines every region enclosed by labelled pixels: a large,
low one surrounded by one colour is a tray floor (small ones are holes and are filled). Pieces next to the
floor whose top face is a filled patch (a block standing in the tray) are not rim pieces even when they
share the tray's colour. :func:`absorb_rim_pieces` then gives back rim pieces an occluder cut off.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np
from scipy import ndimage

from plantorv.logs import get_logger
from plantorv.perception.segmenters.geometric_chroma import chroma_distance as _chroma_distance

if TYPE_CHECKING:
    from plantorv.perception.segmenters.geometric_config import GeometricConfig

log = get_logger("perception")


class _LabelStats:
    """Per-label area, top height and median colour, computed on demand inside each label's bounding box."""

    def __init__(self, labels: np.ndarray, h: np.ndarray, lab: np.ndarray, ab: np.ndarray | None = None) -> None:
        self.labels, self.h, self.lab, self.ab = labels, h, lab, ab
        self.slices = ndimage.find_objects(labels)
        self._cache: dict[int, tuple[int, float, np.ndarray]] = {}

    def top_patch(self, k: int, cell_m: float = 0.004) -> tuple[float, float]:
        """(short side, fill) of the top face of piece ``k`` in the table plane: the top points are binned
        into ``cell_m`` cells and ``fill`` is the occupied fraction of their min-area rectangle (a block's
        top is a filled patch, a tray rim's a strip one wall thick)."""
        if self.ab is None:
            return 0.0, 0.0
        sl = self.slices[k - 1]
        m = self.labels[sl] == k
        hv = self.h[sl][m]
        pts = self.ab[sl][m]
        ok = np.isfinite(hv)
        if ok.sum() < 10:
            return 0.0, 0.0
        hv, pts = hv[ok], pts[ok]
        top = float(np.percentile(hv, 95))
        cells = np.unique(np.floor(pts[hv >= top - 0.006] / cell_m).astype(np.int64), axis=0)
        if cells.shape[0] < 3:
            return 0.0, 0.0
        (_, _), (w, hgt), _ = cv2.minAreaRect(cells.astype(np.float32))
        area = (w + 1.0) * (hgt + 1.0)
        return float(min(w, hgt) + 1.0) * cell_m, float(cells.shape[0]) / float(area)

    def get(self, k: int) -> tuple[int, float, np.ndarray]:
        if k not in self._cache:
            sl = self.slices[k - 1]
            m = self.labels[sl] == k
            hv = self.h[sl][m]
            hv = hv[np.isfinite(hv)]
            top = float(np.percentile(hv, 95)) if hv.size else 0.0
            self._cache[k] = (int(m.sum()), top, np.median(self.lab[sl][m], axis=0))
        return self._cache[k]


def _inside_hull(labels: np.ndarray, k: int, owner: int, fraction: float = 0.9) -> bool:
    """Does piece ``k`` lie inside the convex hull of ``owner`` (an object standing in a tray of the same
    colour, rather than another piece of its rim)?"""
    ys, xs = np.nonzero(labels == owner)
    ky, kx = np.nonzero(labels == k)
    if xs.size < 3 or kx.size == 0:
        return False
    hull = cv2.convexHull(np.stack([xs, ys], axis=1).astype(np.int32))
    x0, y0 = int(min(xs.min(), kx.min())), int(min(ys.min(), ky.min()))
    canvas = np.zeros((int(max(ys.max(), ky.max())) - y0 + 1, int(max(xs.max(), kx.max())) - x0 + 1), np.uint8)
    cv2.fillConvexPoly(canvas, hull - np.array([x0, y0], np.int32), 1)
    return float(canvas[ky - y0, kx - x0].mean()) >= fraction


def absorb_rim_pieces(labels: np.ndarray, h: np.ndarray, lab: np.ndarray, cfg: GeometricConfig,
                       kinds: dict[int, str], ab: np.ndarray) -> np.ndarray:
    """A strip of a tray's colour next to the tray, not standing in it, that together with the tray still
    makes a tray-sized rectangle and lies along that rectangle's outline, is a piece of the rim cut off by
    something in front of it (a bottle hiding the middle of the back wall)."""
    trays = [k for k, v in kinds.items() if v == "tray"]
    if not trays:
        return labels
    st = _LabelStats(labels, h, lab, ab)

    def points(k: int) -> np.ndarray:
        sl = st.slices[k - 1]
        return np.asarray(ab[sl][(labels[sl] == k) & np.isfinite(h[sl])], dtype=np.float32)

    # A tray label may have vanished (merged into another tray's group): only present ones count.
    tray_pts = {t: points(t) for t in trays if t <= len(st.slices) and st.slices[t - 1] is not None}
    out = labels.copy()
    for k in range(1, len(st.slices) + 1):
        if k in kinds or st.slices[k - 1] is None:
            continue
        area, _, k_lab = st.get(k)
        pts = points(k)
        if pts.shape[0] < 5 or _standing(st, k, cfg):
            continue
        for t, tp in tray_pts.items():
            t_area, _, t_lab = st.get(t)
            if tp.shape[0] < 20 or area > 0.5 * t_area or float(_chroma_distance(k_lab, t_lab)) >= cfg.same_color_chroma:
                continue
            if _rim_of(tp, pts, cfg):
                out[out == k] = t
                break
    return out


def _rim_of(tray: np.ndarray, piece: np.ndarray, cfg: GeometricConfig) -> bool:
    """Does ``piece`` (table-plane points) extend the rim of the tray with points ``tray``?"""
    (cx, cy), (w, hgt), ang = cv2.minAreaRect(np.concatenate([tray, piece]) * np.float32(1000.0))
    if max(w, hgt) > 1000.0 * cfg.tray_max_side_m or min(w, hgt) > 1000.0 * cfg.tray_max_side_m * 0.75:
        return False
    rad = np.radians(ang)
    axes = np.array([[np.cos(rad), np.sin(rad)], [-np.sin(rad), np.cos(rad)]])
    half = np.array([w, hgt]) / 2000.0
    uv = np.abs((piece - np.array([cx, cy]) / 1000.0) @ axes.T)
    to_edge = np.min(half - uv, axis=1)  # distance inside the union rectangle to its nearest side
    near_tray = float(np.min(np.abs(_rect_distance(tray, piece)))) <= cfg.rim_margin_m
    return near_tray and float(np.mean(to_edge <= cfg.rim_margin_m)) >= 0.8


def _rect_distance(tray: np.ndarray, piece: np.ndarray) -> np.ndarray:
    """Distance of every ``piece`` point to the tray's own footprint rectangle (0 inside)."""
    (cx, cy), (w, hgt), ang = cv2.minAreaRect(tray * np.float32(1000.0))
    rad = np.radians(ang)
    axes = np.array([[np.cos(rad), np.sin(rad)], [-np.sin(rad), np.cos(rad)]])
    uv = np.abs((piece - np.array([cx, cy]) / 1000.0) @ axes.T) - np.array([w, hgt]) / 2000.0
    return np.asarray(np.hypot(np.maximum(uv[:, 0], 0.0), np.maximum(uv[:, 1], 0.0)))


def _standing(st: _LabelStats, k: int, cfg: GeometricConfig) -> bool:
    side, fill = st.top_patch(k)
    return side >= cfg.standing_min_side_m and fill >= cfg.standing_min_fill


def enclosed_regions(labels: np.ndarray, h: np.ndarray, lab: np.ndarray, cfg: GeometricConfig,
                      kinds: dict[int, str], ab: np.ndarray | None = None) -> np.ndarray:
    """Find tray floors and fill small holes: regions of unlabelled pixels enclosed by labelled ones."""
    # Regions are found with the labelled pixels grown by two pixels, so a gap of up to four pixels in a
    # thin rim (missing depth, an unlucky edge) does not connect a tray floor to the table outside.
    kernel = np.ones((3, 3), np.uint8)
    close = np.ones((5, 5), np.uint8)
    grown = cv2.dilate((labels > 0).astype(np.uint8), close)
    free = (grown == 0).astype(np.uint8)
    n, reg, stats, _ = cv2.connectedComponentsWithStats(free, connectivity=4)
    if n <= 2:
        return labels
    hh, ww = labels.shape
    border = set(np.unique(np.concatenate([reg[0], reg[-1], reg[:, 0], reg[:, -1]])).tolist())
    out = labels.copy()
    st = _LabelStats(labels, h, lab, ab)
    merged: dict[int, int] = {}
    # Largest regions first: a tray floor claims its rim pieces before small holes are looked at.
    for r in sorted(range(1, n), key=lambda i: -int(stats[i, cv2.CC_STAT_AREA])):
        if r in border or stats[r, cv2.CC_STAT_AREA] < 2:
            continue
        x, y, w, hgt = (int(stats[r, i]) for i in range(4))
        x0, y0, x1, y1 = max(0, x - 4), max(0, y - 4), min(ww, x + w + 4), min(hh, y + hgt + 4)
        region = reg[y0:y1, x0:x1] == r
        # Give back the pixel ring the dilation took (only pixels nobody owns).
        region = cv2.dilate(region.astype(np.uint8), close).astype(bool) & (out[y0:y1, x0:x1] == 0)
        # The outer ring only: objects standing inside the region are not part of its enclosure.
        outside = np.zeros((y1 - y0 + 2, x1 - x0 + 2), np.uint8)
        outside[1:-1, 1:-1] = region
        cv2.floodFill(outside, None, (0, 0), 2)
        filled = outside[1:-1, 1:-1] != 2
        ring = cv2.dilate(filled.astype(np.uint8), kernel).astype(bool) & ~filled
        around = out[y0:y1, x0:x1][ring]
        around = around[around > 0]
        if around.size == 0:
            continue
        counts = np.bincount(around)
        owner: int = int(np.argmax(counts))
        area = int(stats[r, cv2.CC_STAT_AREA])
        o_area, o_top, o_lab = st.get(merged.get(owner, owner))
        # Rim pieces split by depth edges: neighbours of the owner's colour count as the same enclosure.
        group: list[int] = [owner]
        for kk in np.flatnonzero(counts):
            k = int(kk)
            if k != owner and counts[k] > 0.03 * around.size:
                k_area, k_top, k_lab = st.get(merged.get(k, k))
                if (float(_chroma_distance(k_lab, o_lab)) < cfg.same_color_chroma and k_top >= cfg.tray_min_top_m
                        and not _inside_hull(out, k, owner) and not _standing(st, merged.get(k, k), cfg)):
                    group.append(k)
        contact = sum(int(counts[k]) for k in group) / around.size
        g_area = sum(st.get(merged.get(k, k))[0] for k in group)
        region_h = h[y0:y1, x0:x1][region]
        region_h = region_h[np.isfinite(region_h)]
        low = region_h.size == 0 or float(np.median(region_h)) < 0.5 * o_top
        log.debug("enclosed region %d: area %d owner %d group %s contact %.2f group area %d top %.3f low %s",
                  r, area, owner, group, contact, g_area, o_top, low)
        is_tray = (contact >= 0.5 and area >= cfg.tray_floor_ratio * g_area and o_top >= cfg.tray_min_top_m and low)
        if is_tray or (owner in kinds and contact >= 0.5):
            kinds[owner] = "tray"
            for k in group[1:]:
                out[out == k] = owner
                merged[k] = owner
            out[y0:y1, x0:x1][region] = owner
        elif counts[owner] >= 0.9 * around.size and area < 0.25 * o_area:
            out[y0:y1, x0:x1][region] = owner  # a hole in an object (no depth, a speck)
    return out
