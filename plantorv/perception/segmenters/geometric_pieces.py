"""Colour pieces of the ``geometric`` segmenter: candidates cut by depth jumps, surface edges and colour.

Boundaries cut the candidates apart: **depth discontinuities**, **chromaticity edges** in linear RGB
(shading multiplies linear RGB, so r/(r+g+b) and g/(r+g+b) are shading-invariant: faces of one block do
not split, touching blocks of different colour do), very strong intensity edges (white next to black),
surface edges (flying pixels, concave creases) and pixels without depth. Connected components of what
remains (4-connectivity), small ones dropped, then every cut pixel joins the nearest component of the
same connected candidate piece (a labelled distance transform). Pixels without depth, and very dark ones,
join only a label of their colour (the black lower block of a stack, whose depth is patchy, must not be
swallowed by the block on top of it); candidate pieces nobody claimed become labels of their own when
some of their pixels stand above the table; touching same-colour pieces whose shared boundary is
depth-continuous merge back (cuts that were not object boundaries). A cut pixel whose nearest label lies
across background grows a label from inside its own piece instead (a tray wall without depth next to a
block on the floor).

These pieces are finer than objects: print and texture cut a real object into many.
:mod:`geometric_reconcile` decides which of them are one object.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np
from scipy import ndimage

from plantorv.perception.segmenters.geometric_chroma import chroma_distance

if TYPE_CHECKING:
    from plantorv.perception.segmenters.geometric_config import GeometricConfig


def big_components(core: np.ndarray, fragment: int) -> np.ndarray:
    """4-connected components of ``core`` with at least ``fragment`` pixels, as labels (the rest 0)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(core.astype(np.uint8), connectivity=4)
    keep = np.zeros(n, dtype=bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= fragment
    return np.where(keep[np.asarray(labels, dtype=np.intp)], labels, 0).astype(np.int32)


def colour_pieces(cand: np.ndarray, valid: np.ndarray, raised: np.ndarray, depth: np.ndarray, feat: np.ndarray,
                  cuts: np.ndarray, discontinuous: np.ndarray, dark: np.ndarray, fragment: int,
                  cfg: GeometricConfig) -> np.ndarray:
    """The colour pieces (see the module docstring) as a label image. ``cand``: candidate pixels;
    ``raised``: pixels with depth above the table; ``cuts``: every boundary pixel; ``discontinuous``:
    pixels next to a depth jump or a surface edge; ``dark``: very dark pixels."""
    labels = big_components(cand & ~cuts, fragment)
    labels = keep_dark_apart(labels, assign_nearest(labels, cand & valid), dark)
    labels = join_same_color(labels, assign_nearest(labels, cand), feat, cfg)
    labels = label_orphans(labels, cand, raised, fragment)
    return merge_continuous(labels, depth, feat, cfg, discontinuous)


def color_edges(feat: np.ndarray, cfg: GeometricConfig) -> np.ndarray:
    s = feat[..., 2]
    chroma = feat[..., :2]
    g = np.zeros(feat.shape[:2], dtype=np.float32)
    for c in range(2):
        gx = np.asarray(cv2.Sobel(chroma[..., c], cv2.CV_32F, 1, 0, ksize=3), dtype=np.float32) / 8.0
        gy = np.asarray(cv2.Sobel(chroma[..., c], cv2.CV_32F, 0, 1, ksize=3), dtype=np.float32) / 8.0
        g += gx * gx + gy * gy
    # Chromaticity is noise for very dark pixels; weight it by how much light there is.
    weight = np.clip(s / 0.15, 0.0, 1.0)
    edges = np.sqrt(g) * weight > cfg.chroma_edge
    logi = np.log(s)
    gx = cv2.Sobel(logi, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(logi, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return np.asarray(edges | (np.sqrt(gx * gx + gy * gy) > cfg.intensity_edge))


def assign_nearest(labels: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Every unlabelled ``allowed`` pixel takes the label of the nearest labelled pixel of the same
    connected piece of ``allowed`` (so a cut never jumps across background)."""
    todo = allowed & (labels == 0)
    if not todo.any() or not (labels > 0).any():
        return labels
    _, pieces = cv2.connectedComponents(allowed.astype(np.uint8), connectivity=8)
    _, nearest = cv2.distanceTransformWithLabels(
        (labels == 0).astype(np.uint8), cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL
    )
    seeds = labels > 0
    lut_label = np.zeros(int(nearest.max()) + 1, dtype=np.int32)
    lut_piece = np.zeros_like(lut_label)
    lut_label[nearest[seeds]] = labels[seeds]
    lut_piece[nearest[seeds]] = pieces[seeds]
    idx = nearest[todo]
    same = lut_piece[idx] == pieces[todo]
    out = labels.copy()
    ys, xs = np.nonzero(todo)
    out[ys[same], xs[same]] = lut_label[idx[same]]
    if not same.all():
        # The nearest labelled pixel lies in another piece (a tray wall without depth whose closest label
        # is the block standing on the floor next to it): grow labels inside the piece instead.
        out = grow_within(out, todo & (out == 0), allowed)
    return out


def grow_within(labels: np.ndarray, todo: np.ndarray, allowed: np.ndarray, max_steps: int = 400) -> np.ndarray:
    """Geodesic label growth: ``todo`` pixels take a neighbour's label one pixel per step, moving only
    through ``allowed`` pixels (a label never jumps across background)."""
    ys, xs = np.nonzero(todo)
    hh, ww = labels.shape
    pad = 2
    y0, y1 = max(0, int(ys.min()) - pad), min(hh, int(ys.max()) + pad + 1)
    x0, x1 = max(0, int(xs.min()) - pad), min(ww, int(xs.max()) + pad + 1)
    lab = labels[y0:y1, x0:x1].astype(np.float32)  # exact for labels below 2**24
    free = todo[y0:y1, x0:x1] & allowed[y0:y1, x0:x1]
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    for _ in range(max_steps):
        grown = cv2.dilate(lab, cross)
        new = free & (lab == 0) & (grown > 0)
        if not new.any():
            break
        lab[new] = grown[new]
    out = labels.copy()
    out[y0:y1, x0:x1] = lab.astype(np.int32)
    return out


def merge_continuous(labels: np.ndarray, depth: np.ndarray, feat: np.ndarray, cfg: GeometricConfig,
                      discontinuous: np.ndarray | None = None) -> np.ndarray:
    """Undo cuts that were not object boundaries: two touching pieces of the same colour whose shared
    boundary is mostly depth-continuous are one object (a tray rim cut where its thin walls meet depth
    edges). Touching same-colour objects were never cut apart by anything but a depth jump, so this
    cannot merge what the edges separated for a reason."""
    z = np.where(np.isfinite(depth), depth, np.nan)
    keys: list[np.ndarray] = []
    cont: list[np.ndarray] = []
    if discontinuous is not None:  # a jump smeared over a few pixels, a crease: not continuous either
        z = np.where(cv2.dilate(discontinuous.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0, np.float32(1e3), z)
    for a, b, za, zb in ((labels[:, :-1], labels[:, 1:], z[:, :-1], z[:, 1:]),
                         (labels[:-1], labels[1:], z[:-1], z[1:])):
        sel = (a != b) & (a > 0) & (b > 0)
        if not sel.any():
            continue
        lo, hi = np.minimum(a[sel], b[sel]).astype(np.int64), np.maximum(a[sel], b[sel]).astype(np.int64)
        dz = np.abs(za[sel] - zb[sel])
        known = np.isfinite(dz)  # pairs without depth on one side say nothing either way
        thr = cfg.depth_jump_m + cfg.depth_jump_rel * np.nan_to_num(za[sel], nan=0.0)
        keys.append(lo * (int(labels.max()) + 1) + hi)
        cont.append(np.where(known, (dz < thr).astype(np.int8), np.int8(-1)))
    if not keys:
        return labels
    k = np.concatenate(keys)
    c = np.concatenate(cont)
    uniq, inv = np.unique(k, return_inverse=True)
    total = np.bincount(inv, weights=(c >= 0).astype(float))
    good = np.bincount(inv, weights=(c == 1).astype(float))
    base = int(labels.max()) + 1
    parent = np.arange(base)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = int(parent[x])
        return x

    slices = ndimage.find_objects(labels)
    color: dict[int, np.ndarray] = {}

    def col(i: int) -> np.ndarray:
        if i not in color:
            sl = slices[i - 1]
            color[i] = np.median(feat[sl][labels[sl] == i], axis=0)
        return color[i]

    for key, n_all, n_good in zip(uniq, total, good, strict=True):
        # A boundary without depth on it says nothing: same-colour objects touching across a depth jump
        # lose exactly those pixels to the sensor's flying-pixel filter, so it never merges.
        if n_all < 3 or n_good < 0.5 * n_all:
            continue
        i, j = int(key // base), int(key % base)
        if float(chroma_distance(col(i), col(j))) < cfg.same_color_chroma:
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([find(i) for i in range(base)])
    return roots[labels].astype(np.int32)


def join_same_color(labels: np.ndarray, proposed: np.ndarray, feat: np.ndarray, cfg: GeometricConfig
                     ) -> np.ndarray:
    """Accept the labels ``proposed`` for unlabelled pixels only where the pixel has the label's colour."""
    new = (proposed > 0) & (labels == 0)
    if not new.any():
        return labels
    ids = np.unique(proposed[new])
    ref = np.zeros((int(proposed.max()) + 1, 3), np.float32)
    slices = ndimage.find_objects(labels, max_label=int(proposed.max()))
    for k in ids:
        sl = slices[k - 1]
        if sl is not None:
            ref[k] = np.median(feat[sl][labels[sl] == k], axis=0)
    ok = new.copy()
    ok[new] = chroma_distance(feat[new], ref[proposed[new]]) < cfg.same_color_chroma
    out = labels.copy()
    out[ok] = proposed[ok]
    return out


def keep_dark_apart(labels: np.ndarray, proposed: np.ndarray, dark: np.ndarray) -> np.ndarray:
    """``proposed`` (labels grown over unlabelled pixels), except that a dark pixel does not join a label
    that is not dark itself: those pixels stay free to form the dark object they belong to."""
    new = (proposed != labels) & (proposed > 0)
    if not (new & dark).any():
        return proposed
    n = int(proposed.max()) + 1
    seeds = labels > 0
    dark_share = np.bincount(labels[seeds], weights=dark[seeds].astype(np.float64), minlength=n)
    size = np.bincount(labels[seeds], minlength=n)
    dark_label = dark_share > 0.5 * np.maximum(size, 1)
    out = proposed.copy()
    out[new & dark & ~dark_label[proposed]] = 0
    return out


def depth_field_of_view(valid: np.ndarray) -> np.ndarray:
    """The part of the colour image the depth camera covers: the convex hull of the pixels with depth.
    Outside it a missing depth says nothing about the surface."""
    ys, xs = np.nonzero(valid[::4, ::4])
    fov = np.zeros(valid.shape, np.uint8)
    if xs.size >= 3:
        hull = cv2.convexHull(np.stack([xs * 4, ys * 4], axis=1).astype(np.int32))
        cv2.fillConvexPoly(fov, hull, 1)
    return fov.astype(bool)


def label_orphans(labels: np.ndarray, cand: np.ndarray, high: np.ndarray, min_area: int) -> np.ndarray:
    """Candidate pieces that received no label at all (e.g. a black object whose depth is mostly
    missing, so every core fragment was too small) become objects of their own — if some of their
    pixels do have depth above the table (a dark background region without depth has none)."""
    orphan = (cand & (labels == 0)).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(orphan, connectivity=8)
    raised = np.bincount(lab[high & (orphan > 0)], minlength=n)
    area = stats[:, cv2.CC_STAT_AREA]
    ok = (area >= min_area) & (raised >= np.maximum(3, 0.02 * area))
    big = np.flatnonzero(ok[1:]) + 1
    if big.size == 0:
        return labels
    out = labels.copy()
    lut = np.zeros(n, dtype=np.int32)
    lut[big] = int(labels.max()) + 1 + np.arange(big.size)
    sel = lut[lab] > 0
    out[sel] = lut[lab][sel]
    return out
