"""Aggregate frame matches into the paper's metrics, plus what the paper lacks.

Paper (``paper`` matching): semantic recall per scene as a set ratio, averaged over scenes (macro);
position error = distance from the bbox centre to the reference pixel over all matched, localised objects
(micro), reported as median and RMSE (plus mean, std, sample variance, min, max, share under 25/50 px);
depth error = |prediction − reference| over matched objects with a valid depth on both sides, median and
RMSE (the RMSE of absolute errors equals that of the signed ones).

Added: set precision (macro over scenes with predictions), instance recall and precision of the one-to-one
matching (micro), the same position and depth statistics under one-to-one matching, depth coverage
(matched objects that have a depth), the metric 3-D position error the paper's table builders read but
never compute (bbox centre and reference pixel deprojected at their depths), and the grasp-point errors (``grasp_px`` against the reference pixel,
``grasp_depth_mm`` against the reference depth) when scenes carry them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from plantorv.evaluation.matching import FrameMatch, MatchMode, ObjectRow
from plantorv.model.base import Frozen


class ErrorStats(Frozen):
    n: int
    mean: float
    median: float
    rmse: float
    std: float
    var: float | None  # sample variance (ddof 1), None for a single value
    min: float
    max: float
    under_25: float  # share of values below 25 (px: the paper's thresholds)
    under_50: float


def error_stats(values: Sequence[float]) -> ErrorStats | None:
    """Statistics of non-negative errors (absolute values are taken); ``None`` when there are none."""
    a = np.abs(np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64))
    if a.size == 0:
        return None
    return ErrorStats(
        n=int(a.size),
        mean=float(a.mean()),
        median=float(np.median(a)),
        rmse=float(np.sqrt(np.mean(a * a))),
        std=float(a.std()),
        var=float(a.var(ddof=1)) if a.size > 1 else None,
        min=float(a.min()),
        max=float(a.max()),
        under_25=float(np.mean(a < 25.0)),
        under_50=float(np.mean(a < 50.0)),
    )


class ModeMetrics(Frozen):
    """Localisation and depth statistics under one matching mode."""

    mode: MatchMode
    matched: int
    duplicates: int
    missed: int
    extra: int
    ignored: int
    position_px: ErrorStats | None
    position_mm: ErrorStats | None = None  # 3-D, bbox centre and reference deprojected at their depths
    depth_mm: ErrorStats | None
    depth_coverage: float | None  # matched objects with a valid depth / matched objects
    grasp_px: ErrorStats | None
    grasp_depth_mm: ErrorStats | None


class RunMetrics(Frozen):
    frames: int
    recall: float  # the paper's: macro mean of per-scene set recall, in [0, 1]
    precision: float | None  # macro mean of per-scene set precision over scenes with predictions
    recall_1to1: float | None  # matched references / references
    precision_1to1: float | None  # matched predictions / non-ignored predictions
    paper: ModeMetrics
    one_to_one: ModeMetrics


def _mode_metrics(mode: MatchMode, matches: Sequence[FrameMatch]) -> ModeMetrics:
    rows: list[ObjectRow] = [r for m in matches for r in m.rows]
    matched = [r for r in rows if r.status == "matched"]
    with_depth = [r.depth_error_mm for r in matched if r.depth_error_mm is not None]
    return ModeMetrics(
        mode=mode,
        matched=len(matched),
        duplicates=sum(1 for r in rows if r.status == "duplicate"),
        missed=sum(1 for r in rows if r.status == "missed"),
        extra=sum(1 for r in rows if r.status == "extra"),
        ignored=sum(1 for r in rows if r.status == "ignored"),
        position_px=error_stats([r.position_error_px for r in matched if r.localized and r.position_error_px is not None]),
        position_mm=error_stats([r.position_error_mm for r in matched if r.position_error_mm is not None]),
        depth_mm=error_stats(with_depth),
        depth_coverage=len(with_depth) / len(matched) if matched else None,
        grasp_px=error_stats([r.grasp_error_px for r in matched if r.grasp_error_px is not None]),
        grasp_depth_mm=error_stats([r.grasp_depth_error_mm for r in matched if r.grasp_depth_error_mm is not None]),
    )


def aggregate(paper: Sequence[FrameMatch], one_to_one: Sequence[FrameMatch]) -> RunMetrics:
    """Metrics of a run from its per-frame matches (the same frames under both modes)."""
    if not paper:
        raise ValueError("no scored frame to aggregate")
    precisions = [m.precision for m in paper if m.precision is not None]
    refs = sum(m.n_refs for m in one_to_one)
    preds = sum(m.n_preds for m in one_to_one)
    matched = sum(m.count("matched") for m in one_to_one)
    return RunMetrics(
        frames=len(paper),
        recall=float(np.mean([m.recall for m in paper])),
        precision=float(np.mean(precisions)) if precisions else None,
        recall_1to1=matched / refs if refs else None,
        precision_1to1=matched / preds if preds else None,
        paper=_mode_metrics("paper", paper),
        one_to_one=_mode_metrics("one-to-one", one_to_one),
    )
