"""Automatic mask generation maths, after Segment Anything's ``SamAutomaticMaskGenerator``.

Pure numpy/OpenCV, independent of how the decoder is run: the point grid, the stability score,
boxes of masks, greedy box NMS, and the removal of small islands and holes.
"""

from __future__ import annotations

import cv2
import numpy as np


def point_grid(points_per_side: int) -> np.ndarray:
    """(n*n, 2) points in [0, 1]², cell centres of an n×n grid, as (x, y)."""
    offset = 1.0 / (2 * points_per_side)
    side = np.linspace(offset, 1 - offset, points_per_side)
    xs, ys = np.meshgrid(side, side)
    return np.stack([xs.ravel(), ys.ravel()], axis=-1)


def stability_scores(logits: np.ndarray, threshold: float, offset: float) -> np.ndarray:
    """IoU between the masks thresholded at ``threshold ± offset``: (B, H, W) → (B,).

    A mask whose logits cross the threshold steeply barely changes, so it scores near 1.
    """
    flat = logits.reshape(logits.shape[0], -1)
    inter = (flat > threshold + offset).sum(axis=1, dtype=np.int64)
    union = (flat > threshold - offset).sum(axis=1, dtype=np.int64)
    return np.where(union > 0, inter / np.maximum(union, 1), 0.0)


def mask_boxes(masks: np.ndarray) -> np.ndarray:
    """(B, H, W) bool → (B, 4) float boxes x0, y0, x1, y1 (inclusive pixel edges); empty → zeros."""
    out = np.zeros((masks.shape[0], 4), dtype=np.float64)
    rows = np.asarray(masks.any(axis=2))
    cols = np.asarray(masks.any(axis=1))
    for i in range(masks.shape[0]):
        ys, xs = np.flatnonzero(rows[i]), np.flatnonzero(cols[i])
        if xs.size:
            out[i] = (xs[0], ys[0], xs[-1], ys[-1])
    return out


def box_iou(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    x0 = np.maximum(box[0], boxes[:, 0])
    y0 = np.maximum(box[1], boxes[:, 1])
    x1 = np.minimum(box[2], boxes[:, 2])
    y1 = np.minimum(box[3], boxes[:, 3])
    inter = np.clip(x1 - x0 + 1, 0, None) * np.clip(y1 - y0 + 1, 0, None)
    area = (box[2] - box[0] + 1) * (box[3] - box[1] + 1)
    areas = (boxes[:, 2] - boxes[:, 0] + 1) * (boxes[:, 3] - boxes[:, 1] + 1)
    return np.asarray(inter / np.maximum(area + areas - inter, 1e-9), dtype=np.float64)


def box_nms(boxes: np.ndarray, scores: np.ndarray, iou_threshold: float) -> np.ndarray:
    """Indices kept by greedy NMS, highest score first (stable for ties)."""
    order = np.argsort(-scores, kind="stable")
    keep: list[int] = []
    while order.size:
        i = int(order[0])
        keep.append(i)
        if order.size == 1:
            break
        rest = order[1:]
        order = rest[box_iou(boxes[i], boxes[rest]) <= iou_threshold]
    return np.asarray(keep, dtype=np.int64)


def remove_small_regions(mask: np.ndarray, min_area: int, mode: str) -> tuple[np.ndarray, bool]:
    """Drop islands (``mode="islands"``) or fill holes (``"holes"``) smaller than ``min_area`` px.

    As in SAM, when every island is small the largest is kept rather than emptying the mask.
    """
    holes = mode == "holes"
    work = (~mask if holes else mask).astype(np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(work, connectivity=8)
    sizes = stats[1:, cv2.CC_STAT_AREA]
    small = [i + 1 for i, s in enumerate(sizes) if s < min_area]
    if not small:
        return mask, False
    fill = [0, *small]  # holes: the mask (label 0 of ~mask) plus the small holes
    if not holes:
        fill = [i for i in range(1, n) if i not in small]
        if not fill:
            fill = [int(np.argmax(sizes)) + 1]
    return np.isin(labels, fill), True


def clean_mask(mask: np.ndarray, min_area: int) -> tuple[np.ndarray, bool]:
    """Fill small holes, then drop small islands; says whether anything changed."""
    m, changed_h = remove_small_regions(mask, min_area, "holes")
    m, changed_i = remove_small_regions(m, min_area, "islands")
    return m, changed_h or changed_i
