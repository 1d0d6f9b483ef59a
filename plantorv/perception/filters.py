"""Mask filters: the paper's post-segmentation rules as one configurable step used by every backend.

Rules, in order (perception-and-evaluation.md §3.2 for the paper's values):

1. **empty** masks are dropped.
2. **background**: a mask covering ≥ ``background_min_area_pct`` of the image (15 %) is a table or wall.
3. **dominant plane**: a mask whose valid points lie within ``plane_band_m`` of the support plane for at
   least ``plane_fraction`` of them is a piece of the table, not an object.
4. **area band**: kept when the area is within [``min_area_pct``, ``max_area_pct``] (0.35–6.5 %), or above
   ``large_area_pct`` (10 %, a robot-arm candidate, flagged ``kind_hint="robot"``). ``None`` disables a
   bound. The paper's band is tuned to SAM masks on 1080p frames of its camera height; a 4 cm block at
   0.9 m covers ~0.1 % of a 1080p image, so each backend declares its own defaults
   (``default_filters`` on the class): the geometric segmenter uses 0.01–15 % without robot band.
5. **redundancy**, a consistent rule (unlike the paper's, which keeps the larger mask of a pair at IoU
   (0.01, 0.4] and the smaller above 0.4, against its own docstring): two masks with IoU ≥
   ``iou_duplicate`` are the same object and the one with the higher score survives (ties: the larger).
   A mask lying mostly (≥ ``containment``) inside a larger one is *not* dropped — a block in a tray, a
   block on a block — instead the container loses the contained pixels, so masks end up disjoint.

:func:`apply_filters` returns the kept segments and, for every dropped one, its index and the reason
(logged at ``-v``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from plantorv.logs import get_logger
from plantorv.perception.base import Segment

log = get_logger("perception")


@dataclass(frozen=True, slots=True)
class FilterConfig:
    background_min_area_pct: float = 15.0
    min_area_pct: float | None = 0.35
    max_area_pct: float | None = 6.5
    large_area_pct: float | None = 10.0
    iou_duplicate: float = 0.6
    containment: float = 0.85
    plane_band_m: float = 0.004
    plane_fraction: float = 0.9


PAPER_FILTERS = FilterConfig()


@dataclass(frozen=True, slots=True)
class Dropped:
    index: int
    reason: str


def apply_filters(
    segments: list[Segment], config: FilterConfig | None = None, heights_m: np.ndarray | None = None
) -> tuple[list[Segment], list[Dropped]]:
    """Filter ``segments``; ``heights_m`` (H, W) above the support plane enables the plane rule."""
    cfg = config or PAPER_FILTERS
    dropped: list[Dropped] = []
    survivors: list[tuple[int, Segment]] = []
    for i, s in enumerate(segments):
        m = np.asarray(s.mask, dtype=bool)
        area = int(m.sum())
        pct = 100.0 * area / m.size if m.size else 0.0
        reason = _single_reason(m, area, pct, cfg, heights_m)
        if reason:
            dropped.append(Dropped(i, reason))
            continue
        if cfg.large_area_pct is not None and pct > cfg.large_area_pct and s.kind_hint is None:
            s = replace(s, kind_hint="robot")
        survivors.append((i, s if s.mask.dtype == bool else replace(s, mask=m)))
    kept = _dedupe(survivors, cfg, dropped)
    for d in dropped:
        log.info("filter: dropped mask %d: %s", d.index, d.reason)
    return kept, dropped


def _single_reason(m: np.ndarray, area: int, pct: float, cfg: FilterConfig, heights_m: np.ndarray | None) -> str:
    if area == 0:
        return "empty mask"
    if pct >= cfg.background_min_area_pct:
        return f"background: covers {pct:.1f}% of the image (>= {cfg.background_min_area_pct}%)"
    if heights_m is not None:
        hv = heights_m[m]
        hv = hv[np.isfinite(hv)]
        if hv.size and float(np.mean(np.abs(hv) < cfg.plane_band_m)) >= cfg.plane_fraction:
            return f"support plane: {np.mean(np.abs(hv) < cfg.plane_band_m):.0%} of its points lie on the table"
    large = cfg.large_area_pct is not None and pct > cfg.large_area_pct
    if cfg.min_area_pct is not None and pct < cfg.min_area_pct:
        return f"too small: {pct:.3f}% of the image (< {cfg.min_area_pct}%)"
    if cfg.max_area_pct is not None and pct > cfg.max_area_pct and not large:
        return f"too large: {pct:.2f}% of the image (> {cfg.max_area_pct}%)"
    return ""


def _dedupe(items: list[tuple[int, Segment]], cfg: FilterConfig, dropped: list[Dropped]) -> list[Segment]:
    # Visit larger masks first so containers are known before what they contain.
    order = sorted(items, key=lambda t: -int(t[1].mask.sum()))
    kept: list[tuple[int, Segment]] = []
    for i, s in order:
        m = s.mask
        area = int(m.sum())
        duplicate_of = None
        for j, (ki, ks) in enumerate(kept):
            inter = int(np.logical_and(m, ks.mask).sum())
            if inter == 0:
                continue
            k_area = int(ks.mask.sum())
            iou = inter / (area + k_area - inter)
            if iou >= cfg.iou_duplicate:
                duplicate_of = (j, ki, iou)
                break
            if inter >= cfg.containment * area:
                # `s` sits inside the (larger) kept mask: carve it out of the container.
                kept[j] = (ki, replace(ks, mask=ks.mask & ~m))
        if duplicate_of is None:
            kept.append((i, s))
            continue
        j, ki, iou = duplicate_of
        other = kept[j][1]
        if s.score > other.score:
            kept[j] = (i, s)
            dropped.append(Dropped(ki, f"duplicate of mask {i} (IoU {iou:.2f}, lower score)"))
        else:
            dropped.append(Dropped(i, f"duplicate of mask {ki} (IoU {iou:.2f})"))
    kept = [(i, s) for i, s in kept if s.mask.any()]
    kept.sort(key=lambda t: t[0])
    return [s for _, s in kept]
