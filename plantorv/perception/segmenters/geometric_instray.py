"""Objects standing in a tray of their own colour, for the ``geometric`` segmenter (step 8 of its docstring).

No colour edge separates a red block from the red tray it stands in, and near a wall the block's top
can be depth-continuous with the wall behind it, so the block may end up inside the tray's label. The
physical cue that always remains is height: in the table plane a tray's points well above its floor are
its walls, strips one wall thick; a block standing on the floor is a filled patch well above the floor
that is much wider than a wall. :func:`split_standing` rasterises every tray's high points in the table
plane, opens them with a disc wider than a wall (the rim vanishes, blocks stay) and gives every
remaining patch, with the tray pixels above the floor over it, a label of its own.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import cv2
import numpy as np
from scipy import ndimage

from plantorv.logs import get_logger

if TYPE_CHECKING:
    from plantorv.perception.segmenters.geometric_config import GeometricConfig

log = get_logger("perception")

_CELL_M = 0.003  # table-plane raster cell: a 5 mm wall spans about two cells
_ABOVE_FLOOR_M = 0.012  # "well above the floor": clear of floor noise and flying pixels at the wall's foot
_OPEN_M = 0.015  # opening disc diameter: wider than a wall plus its noise, narrower than a block's top
_MAX_HOLE_CELLS = 8  # holes in a top face up to ~3 cm² are sampling gaps
_FOOT_M = 0.003  # tray pixels above the floor this much over a patch belong to the object (its side faces)


def split_standing(labels: np.ndarray, h: np.ndarray, cfg: GeometricConfig, kinds: dict[int, str],
                   ab: np.ndarray, depth_edges: np.ndarray | None = None) -> np.ndarray:
    """Cut objects standing on a tray's floor out of the tray's label (see the module docstring).
    ``depth_edges`` (pixels next to a depth jump) separate neighbouring objects whose patches touch."""
    trays = [k for k, v in kinds.items() if v == "tray"]
    if not trays:
        return labels
    slices = ndimage.find_objects(labels)
    out = labels.copy()
    next_label = int(labels.max()) + 1
    for t in trays:
        if t > len(slices) or slices[t - 1] is None:
            continue
        sl = slices[t - 1]
        m = (labels[sl] == t) & np.isfinite(h[sl])
        if int(m.sum()) < 50:
            continue
        hv = h[sl][m]
        pts = ab[sl][m].astype(np.float64)
        floor = float(np.percentile(hv, 25))  # the floor is most of a tray's visible area
        patches = _standing_patches(pts, hv, floor, cfg)
        if patches is None:
            continue
        grid, origin = patches
        cells = np.floor((pts - origin) / _CELL_M).astype(np.int64)
        inside = (cells[:, 0] >= 0) & (cells[:, 1] >= 0) & (cells[:, 0] < grid.shape[1]) & (cells[:, 1] < grid.shape[0])
        pid = np.zeros(hv.shape, np.int32)
        pid[inside] = grid[cells[inside, 1], cells[inside, 0]]
        pid[hv < floor + _FOOT_M] = 0
        ys, xs = np.nonzero(m)
        for p in range(1, int(grid.max()) + 1):
            sel = pid == p
            if not sel.any():
                continue
            piece = np.zeros(m.shape, bool)
            piece[ys[sel], xs[sel]] = True
            edges = None if depth_edges is None else depth_edges[sl]
            for part in _split_by_edges(piece, edges):
                out[sl][part] = next_label
                log.debug("tray %d: object standing on its floor split off as %d (%d px)", t, next_label,
                          int(part.sum()))
                next_label += 1
    return out


def _split_by_edges(piece: np.ndarray, edges: np.ndarray | None, min_share: float = 0.15) -> list[np.ndarray]:
    """One patch may hold two objects a few mm apart (two blocks side by side): pieces of it that depth
    jumps separate and that are large are objects of their own; the edge pixels join the nearest one."""
    if edges is None:
        return [piece]
    core = (piece & ~edges).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=4)
    big = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= max(20.0, min_share * float(piece.sum()))]
    if len(big) <= 1:
        return [piece]
    seeds = np.zeros(piece.shape, np.int32)
    for j, i in enumerate(big, start=1):
        seeds[lab == i] = j
    _, nearest = cv2.distanceTransformWithLabels((seeds == 0).astype(np.uint8), cv2.DIST_L2, 3,
                                                  labelType=cv2.DIST_LABEL_PIXEL)
    lut = np.zeros(int(nearest.max()) + 1, np.int32)
    lut[nearest[seeds > 0]] = seeds[seeds > 0]
    owner = lut[nearest]
    return [piece & (owner == j) for j in range(1, len(big) + 1)]


def _standing_patches(pts: np.ndarray, hv: np.ndarray, floor: float, cfg: GeometricConfig
                      ) -> tuple[np.ndarray, np.ndarray] | None:
    """Label raster (rows = second table axis) of the patches well above ``floor`` that are wider than a
    wall, slightly grown to cover the object's side faces, and the raster's origin; None without any."""
    high = hv > floor + _ABOVE_FLOOR_M
    if int(high.sum()) < 20:
        return None
    origin = pts.min(axis=0) - 2 * _CELL_M
    size = np.floor((pts.max(axis=0) - origin) / _CELL_M).astype(np.int64) + 3
    cells = np.floor((pts[high] - origin) / _CELL_M).astype(np.int64)
    occ = np.zeros((int(size[1]), int(size[0])), np.uint8)
    occ[cells[:, 1], cells[:, 0]] = 1
    # Fill small holes (cells no pixel hit at low resolution, missing depth), then open: strips one wall
    # thick vanish. Not a closing: that would bridge the few-mm gap between two blocks side by side; not
    # every hole: the rim encloses the whole floor.
    holes = ndimage.binary_fill_holes(occ) & (occ == 0)
    n_h, hole_lab, hole_stats, _ = cv2.connectedComponentsWithStats(holes.astype(np.uint8), connectivity=4)
    small = np.zeros(n_h, bool)
    small[1:] = hole_stats[1:, cv2.CC_STAT_AREA] <= _MAX_HOLE_CELLS
    occ[small[hole_lab]] = 1
    d = max(3, int(round(_OPEN_M / _CELL_M)) | 1)
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))
    opened = cv2.morphologyEx(occ, cv2.MORPH_OPEN, disc)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=4)
    grid = np.zeros_like(lab)
    min_side = cfg.standing_min_side_m / _CELL_M
    kept = 0
    for i in range(1, n):
        ys, xs = np.nonzero(lab == i)
        (_, _), (w, hgt), _ = cv2.minAreaRect(np.stack([xs, ys], axis=1).astype(np.float32))
        short, area = min(w, hgt) + 1.0, (w + 1.0) * (hgt + 1.0)
        if short < min_side or float(xs.size) / area < cfg.standing_min_fill:
            continue
        kept += 1
        # Back to the unopened footprint, one cell wider: the object's edges and side faces.
        grow = cv2.dilate((lab == i).astype(np.uint8), np.ones((3, 3), np.uint8), iterations=1)
        grid[(grow > 0) & (cv2.dilate(occ, np.ones((3, 3), np.uint8)) > 0) & (grid == 0)] = kept
    return (grid, origin) if kept else None
