"""A support hidden under what it carries: the low band a small block shows under a wider one.

A wider block on a narrower one hides the lower block's top and most of its sides; from a camera 35–60°
above the table what shows is a band at its foot, often lower than the candidates' minimum height
(:attr:`GeometricConfig.min_height_m`, which keeps tray floors and table noise out). The object on it is
seen, and seen *floating*: its lowest visible point stands a block's height above the table. Something
carries it. Where the pixels next to such an object, below its foot and above the table's noise, are of a
colour that is neither the table's nor its own, and form a patch of a few square centimetres, that patch
is the hidden support and becomes an object of its own.

A band touching any object other than the one it carries is a part of that one. Nothing is added next
to an object that stands on the table or on something already found (the pixels
under it are labelled then), nor where the band has the object's own colour or the table's, or a colour on
the line between them and beyond (a real object whose foot lost its depth shows its colour mixed with the
table's there, or deepened in its own shadow).
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

from plantorv.perception.geometry import TOP_PERCENTILE, lowest_visible
from plantorv.perception.segmenters.geometric_chroma import chroma_distance

# An object whose foot is this far above the table stands on something: the smallest block's height, less
# noise. (Real objects standing on the table, their feet lost at grazing angles, show 17-24 mm.)
FLOAT_M = 0.027
BAND_MIN_M = 0.003  # the band's pixels stand this far above the table (and 4 noise σ) ...
BAND_OVER_FOOT_M = 0.005  # ... and no higher than the carried object's foot plus this
REACH_FRAC = 1.0 / 96.0  # band pixels within this fraction of the image width of the carried object
UNIFORM_SHARE = 0.8  # a carrier of one colour: this share of its pixels is of its median colour
MIN_SURFACE_M2 = 2.5e-4  # the band shows at least 2.5 cm² (a 3 cm block under a 5 cm one: 4-6)


def _shade_of(band: np.ndarray, carrier: np.ndarray, table: np.ndarray, same_color: float) -> bool:
    """Is the band's chromaticity on the line from the table's through the carrier's and beyond — a mix of
    the two at the carrier's foot, or the carrier's own colour deepened in its shadow (real red cans show
    a more saturated red rim)?"""
    d = carrier[:2] - table[:2]
    off = band[:2] - table[:2]
    t = max(float(off @ d) / max(float(d @ d), 1e-9), 0.0)
    return float(np.hypot(*(off - t * d))) < same_color


def hidden_supports(labels: np.ndarray, h: np.ndarray, depth: np.ndarray, feat: np.ndarray, table_ref: np.ndarray,
                    sigma: np.ndarray, kinds: dict[int, str], fx: float, table_chroma: float, same_color: float
                    ) -> np.ndarray:
    """``labels`` with a new label for each hidden support found (see the module's text)."""
    out = labels
    nxt = int(labels.max()) + 1
    hh, ww = labels.shape
    reach = max(2, round(ww * REACH_FRAC))
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    free_colour = chroma_distance(feat, table_ref) > 2.0 * table_chroma
    valid = np.isfinite(depth) & np.isfinite(h)
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None or kinds.get(k) == "tray":
            continue
        m = labels[sl] == k
        colour = np.median(feat[sl][m], axis=0)
        mv = m & valid[sl]
        hv = h[sl][mv]
        if hv.size < 20:
            continue
        foot = lowest_visible(hv, float(np.percentile(hv, TOP_PERCENTILE)))
        taken = np.zeros_like(m)  # pixels of the band that had joined the carrier
        if foot < FLOAT_M:
            # The band's shaded part may have joined the carrier: a carrier of one colour, whose pixels
            # of another colour all lie below where its own colour ends, floats on them.
            own = mv & (chroma_distance(feat[sl], colour) <= same_color)
            if int(own.sum()) < 20 or own.sum() < UNIFORM_SHARE * mv.sum():
                continue
            foot = lowest_visible(h[sl][own], float(np.percentile(h[sl][own], TOP_PERCENTILE)))
            other = mv & ~own
            if foot < FLOAT_M or int((other & (h[sl] > foot)).sum()) > (1.0 - UNIFORM_SHARE) / 2.0 * int(mv.sum()):
                continue
            taken = other & (h[sl] < foot)
        y0, y1 = max(0, sl[0].start - reach), min(hh, sl[0].stop + reach)
        x0, x1 = max(0, sl[1].start - reach), min(ww, sl[1].stop + reach)
        win = (slice(y0, y1), slice(x0, x1))
        near = cv2.dilate((out[win] == k).astype(np.uint8), disk) > 0
        hw = h[win]
        free = out[win] == 0
        free[sl[0].start - y0: sl[0].stop - y0, sl[1].start - x0: sl[1].stop - x0] |= taken
        band = (near & free & valid[win] & free_colour[win]
                & (hw > np.maximum(BAND_MIN_M, 4.0 * sigma[win])) & (hw < foot + BAND_OVER_FOOT_M)
                & (chroma_distance(feat[win], colour) > same_color))
        if not band.any():
            continue
        n, comp, stats, _ = cv2.connectedComponentsWithStats(band.astype(np.uint8), connectivity=8)
        for c in range(1, n):
            piece = comp == c
            if _shade_of(np.median(feat[win][piece], axis=0), colour, table_ref, same_color):
                continue
            rim = cv2.dilate(piece.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0
            if np.any((out[win][rim] != 0) & (out[win][rim] != k)):
                continue  # it touches another object: a part of that one, not a support out of sight
            z = depth[win][piece]
            zc = float(np.median(z[np.isfinite(z)]))
            if float(stats[c, cv2.CC_STAT_AREA]) * (zc / fx) ** 2 < MIN_SURFACE_M2:
                continue
            if out is labels:
                out = labels.copy()
            out[win][piece] = nxt
            nxt += 1
    return out
