"""Print and texture: how much colour structure a piece has inside it, away from its own outline.

A uniformly coloured block shows colour edges only along its outline; a printed box, a labelled can or
a patterned cup shows them all over. Colour may separate two touching pieces only when both are
uniform (:mod:`geometric_reconcile`): then the edge between them is the edge between two objects, not a
picture on one.
"""

from __future__ import annotations

import cv2
import numpy as np


def texture_share(labels: np.ndarray, color_edges: np.ndarray, band_px: int) -> np.ndarray:
    """Per label (index = label id): the share of its pixels farther than ``band_px`` from its outline
    that lie on a colour edge (0 for labels with no such interior)."""
    n = int(labels.max()) + 1
    k = np.ones((2 * band_px + 1, 2 * band_px + 1), np.uint8)
    lab = labels.astype(np.float32)  # exact below 2**24 labels
    interior = (cv2.dilate(lab, k) == cv2.erode(lab, k)) & (labels > 0)
    total = np.bincount(labels[interior], minlength=n).astype(np.float64)
    edged = np.bincount(labels[interior & color_edges], minlength=n).astype(np.float64)
    out = np.zeros(n, dtype=np.float64)
    np.divide(edged, total, out=out, where=total > 0)
    return out


def segment_texture(pieces: np.ndarray, segments: np.ndarray, texture: np.ndarray, area: np.ndarray) -> np.ndarray:
    """Per surface segment: the area-weighted texture share of the colour pieces lying mostly on it (the
    lines between pieces are not counted: two uniform blocks stacked measure as uniform)."""
    m = int(segments.max()) + 1
    n = int(pieces.max()) + 1
    sel = (pieces > 0) & (segments > 0)
    overlap = np.zeros((n, m), dtype=np.int64)
    np.add.at(overlap, (pieces[sel], segments[sel]), 1)
    home = overlap.argmax(axis=1)
    weight = np.where(overlap.max(axis=1) > 0, area, 0).astype(np.float64)
    num = np.bincount(home, weights=weight * texture[:n], minlength=m)
    den = np.bincount(home, weights=weight, minlength=m)
    out = np.zeros(m)
    np.divide(num, den, out=out, where=den > 0)
    return out
