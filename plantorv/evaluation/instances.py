"""Instance-segmentation scores of predicted object masks against a hand-labelled instance image.

Matching is one to one: every (truth, prediction) pair with IoU ≥ ``min_iou`` is a candidate, and pairs
are taken in decreasing IoU (with ``min_iou`` ≥ 0.5 and disjoint predictions the assignment is unique
anyway). Per frame:

* **recall**: matched truth objects / truth objects;
* **precision**: matched predictions / predictions (a prediction that is a real object, whole);
* **ratio**: predictions / truth objects (over-segmentation shows as > 1);
* **invented**: predictions lying mostly off every truth object (less than ``on_object`` of their
  pixels on one) — background, floor, furniture, the table edge, the robot;
* **exact count**: as many predictions as objects.

A frame labelled only with its object count (``count_only``) contributes to the count measures alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class InstanceScore:
    """One frame's scores (``truth_masks`` is None for a count-only frame)."""

    n_truth: int
    n_pred: int
    matched: int | None  # None: count-only frame
    invented: int | None
    ious: tuple[float, ...] = ()  # IoU of every matched pair

    @property
    def recall(self) -> float | None:
        return None if self.matched is None else self.matched / max(self.n_truth, 1)

    @property
    def precision(self) -> float | None:
        if self.matched is None:
            return None
        return self.matched / self.n_pred if self.n_pred else (1.0 if self.n_truth == 0 else 0.0)

    @property
    def ratio(self) -> float:
        return self.n_pred / max(self.n_truth, 1)

    @property
    def exact_count(self) -> bool:
        return self.n_pred == self.n_truth


def label_masks(labels: np.ndarray) -> list[np.ndarray]:
    """The instance masks of a label image (0 = background), in increasing id order."""
    ids = np.unique(labels)
    return [labels == k for k in ids[ids > 0]]


def score_instances(pred: Sequence[np.ndarray], truth: Sequence[np.ndarray] | None, *, n_truth: int | None = None,
                    min_iou: float = 0.5, on_object: float = 0.5) -> InstanceScore:
    """Score predicted boolean masks against truth masks (or only against ``n_truth`` when ``truth`` is None)."""
    if truth is None:
        if n_truth is None:
            raise ValueError("a count-only frame needs n_truth")
        return InstanceScore(n_truth=n_truth, n_pred=len(pred), matched=None, invented=None)
    pairs: list[tuple[float, int, int]] = []
    union_truth = np.zeros_like(truth[0], dtype=bool) if truth else None
    for t in truth:
        if union_truth is not None:
            union_truth |= t
    areas_t = [int(t.sum()) for t in truth]
    invented = 0
    for j, p in enumerate(pred):
        pa = int(p.sum())
        if pa == 0:
            invented += 1
            continue
        on = int((p & union_truth).sum()) if union_truth is not None else 0
        if on < on_object * pa:
            invented += 1
        for i, t in enumerate(truth):
            inter = int((p & t).sum())
            if inter == 0:
                continue
            iou = inter / (pa + areas_t[i] - inter)
            if iou >= min_iou:
                pairs.append((iou, i, j))
    pairs.sort(reverse=True)
    used_t: set[int] = set()
    used_p: set[int] = set()
    ious: list[float] = []
    for iou, i, j in pairs:
        if i in used_t or j in used_p:
            continue
        used_t.add(i)
        used_p.add(j)
        ious.append(iou)
    return InstanceScore(n_truth=len(truth), n_pred=len(pred), matched=len(ious), invented=invented,
                         ious=tuple(ious))


@dataclass(frozen=True, slots=True)
class InstanceTotals:
    frames: int
    n_truth: int
    n_pred: int
    recall: float | None  # micro over frames with masks
    precision: float | None
    ratio: float
    invented_per_frame: float | None
    exact_frames: int


def totals(scores: Sequence[InstanceScore]) -> InstanceTotals:
    masked = [s for s in scores if s.matched is not None]
    nt = sum(s.n_truth for s in masked)
    npred = sum(s.n_pred for s in masked)
    matched = sum(s.matched or 0 for s in masked)
    return InstanceTotals(
        frames=len(scores),
        n_truth=sum(s.n_truth for s in scores),
        n_pred=sum(s.n_pred for s in scores),
        recall=matched / nt if masked and nt else None,
        precision=(matched / npred if npred else None) if masked else None,
        ratio=sum(s.n_pred for s in scores) / max(sum(s.n_truth for s in scores), 1),
        invented_per_frame=(sum(s.invented or 0 for s in masked) / len(masked)) if masked else None,
        exact_frames=sum(s.exact_count for s in scores),
    )
