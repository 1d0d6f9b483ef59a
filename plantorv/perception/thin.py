"""Thin objects lying on the table: a pen, a marker, a ruler, found by colour contrast against the table.

An object a centimetre thick stands out of the table by less than the height the object candidates
need (above the sensor's noise and a tray's floor), so depth alone does not find it. Its colour does:
the table's own colours are learned from the pixels on its plane (a wooden table's grain and plank
gaps included), and pixels over the table whose colour the table rarely shows are candidates. A
candidate patch is an object when it is raised a little (its median height above ``min_rise_m`` and
two noise σ: shadows, stains and printed patterns are flat), shows at least ``min_area_m2`` of
surface and is a compact or elongated patch rather than a scatter (``min_fill`` of its rotated box).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from plantorv.logs import get_logger
from plantorv.perception.segmenters.geometric_chroma import color_bins, piece_distance

log = get_logger("perception")

_BINS = (16, 16, 10)


@dataclass(frozen=True, slots=True)
class ThinConfig:
    rare: float = 0.02  # a colour the table shows at under this share of its densest colour is not the table's
    min_rise_m: float = 0.003
    max_rise_m: float = 0.03  # taller objects are depth candidates already
    min_area_m2: float = 1.5e-4  # 1.5 cm²: a pen 10 cm long and 8 mm wide shows 8 cm²
    min_fill: float = 0.35
    min_width_m: float = 0.004


def thin_objects(feat: np.ndarray, h: np.ndarray, table_px: np.ndarray, free: np.ndarray, sigma: np.ndarray,
                 depth: np.ndarray, fx: float, config: ThinConfig | None = None) -> list[np.ndarray]:
    """Masks of thin objects on the table (see the module docstring). ``feat``: chromaticity features
    (:func:`plantorv.perception.segmenters.geometric_chroma.chromaticity`); ``table_px``: pixels on the
    table's plane; ``free``: pixels over the table that no object claims yet; ``sigma``: the depth noise
    σ(z) per pixel."""
    cfg = config or ThinConfig()
    if int(table_px.sum()) < 500:
        return []
    b = color_bins(feat, _BINS)
    n = _BINS[0] * _BINS[1] * _BINS[2]
    hist = np.bincount(b[table_px], minlength=n).astype(np.float64).reshape(_BINS)
    # Neighbouring bins count too: noise moves a colour across a bin edge.
    smooth = cv2.GaussianBlur(hist.reshape(_BINS[0], -1), (3, 3), 0).reshape(_BINS)
    smooth = smooth + 0.5 * (np.roll(smooth, 1, axis=2) + np.roll(smooth, -1, axis=2))
    density = smooth.ravel() / max(float(smooth.max()), 1.0)
    with np.errstate(invalid="ignore"):
        low = np.isfinite(h) & (h < cfg.max_rise_m)
    cand = free & low & (density[b] < cfg.rare)
    k = max(1, round(min(h.shape) / 240))
    cand = cv2.morphologyEx(cand.astype(np.uint8), cv2.MORPH_OPEN, np.ones((2 * k + 1, 2 * k + 1), np.uint8))
    count, lab, stats, _ = cv2.connectedComponentsWithStats(cand, connectivity=8)
    out: list[np.ndarray] = []
    for i in range(1, count):
        x, y, w, hgt, area = (int(v) for v in stats[i])
        win = lab[y:y + hgt, x:x + w] == i
        hv = h[y:y + hgt, x:x + w][win]
        zv = depth[y:y + hgt, x:x + w][win]
        ok = np.isfinite(hv) & np.isfinite(zv)
        if int(ok.sum()) < 10:
            continue
        z = float(np.median(zv[ok]))
        px_m = z / fx
        if area * px_m * px_m < cfg.min_area_m2:
            continue
        rise = float(np.median(hv[ok]))
        noise = float(np.median(sigma[y:y + hgt, x:x + w][win]))
        if rise < max(cfg.min_rise_m, 2.0 * noise):
            continue  # flat: a shadow, a stain, a printed pattern
        ys, xs = np.nonzero(win)
        (_, _), (rw, rh), _ = cv2.minAreaRect(np.stack([xs, ys], axis=1).astype(np.float32))
        if min(rw, rh) * px_m < cfg.min_width_m or area / max((rw + 1) * (rh + 1), 1.0) < cfg.min_fill:
            continue
        m = np.zeros(h.shape, dtype=bool)
        m[y:y + hgt, x:x + w] = win
        log.debug("thin object: %d px, raised %.1f mm, %.0f x %.0f mm", area, 1000 * rise, rw * px_m * 1000,
                  rh * px_m * 1000)
        out.append(m)
    return out


def thin_alone(labels: np.ndarray, hulls: list[np.ndarray], feat: np.ndarray, h: np.ndarray, on_table: np.ndarray,
               over: np.ndarray, sigma: np.ndarray, depth: np.ndarray, fx: float, same_color: float
               ) -> list[np.ndarray]:
    """The thin objects (:func:`thin_objects`) that are objects of their own, next to the objects already
    found (``labels``, their outlines ``hulls``). Colour inside an object's outline belongs to it (a
    bowl's floor, the lower part of its wall); a patch close to an object, or of its colour nearby, is
    part of it (refining its outline adds what is), or its shadow or smeared edge."""
    free = over.copy()
    for hl in hulls:
        free &= ~hl
    found = thin_objects(feat, h, on_table, free, sigma, depth, fx)
    ww = labels.shape[1]
    disks = [cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * max(lo, round(ww / f)) + 1,) * 2)
             for lo, f in ((3, 80), (6, 20))]
    out: list[np.ndarray] = []
    for m in found:
        mu = m.astype(np.uint8)
        near, close = ([int(k) for k in np.unique(labels[(cv2.dilate(mu, d) > 0) & ~m]) if k > 0] for d in disks)
        colour = np.median(feat[m], axis=0)
        alike = [k for k in close if piece_distance(colour, np.median(feat[labels == k], axis=0)) < same_color]
        if not near and not alike:
            out.append(m)
    return out
