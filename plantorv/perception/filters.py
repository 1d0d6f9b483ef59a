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
5. **robot base** (when the rig knows ``T_base_camera``): pixels whose point lies within
   ``robot_base_radius_m`` of the base frame's z axis are the robot's own base (a UR3 base is a 64 mm
   cylinder at the origin), not a workspace object. A mask made mostly (≥ ``robot_fraction`` of its
   valid points) of such pixels is dropped; any other mask loses them (mixed pixels at the base's foot).
6. **off the table** (when the table's extent is known, :mod:`plantorv.perception.table`): a mask with
   more than ``off_table_fraction`` of its points outside the extent is the floor, furniture or a wall.
7. **floating** (:mod:`plantorv.perception.support`): a mask whose lowest points are more than
   ``max_lift_m`` above the table and that touches no supported mask hangs in the air (a lamp, a hand,
   the robot's gripper), applied after redundancy.
8. **redundancy**, a consistent rule (unlike the paper's, which keeps the larger mask of a pair at IoU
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
from plantorv.model.transform import Transform
from plantorv.perception.base import Segment
from plantorv.perception.support import off_table_share, unsupported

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
    # The UR3 base radius (64 mm) plus sensor noise and mixed pixels; workspace objects stand >= 0.15 m out.
    robot_base_radius_m: float | None = 0.08
    robot_fraction: float = 0.5
    # A mask that fills less than this share of its own bounding box is scattered pixels (a shadow edge,
    # a rim sliver left after carving), not an object; real objects, even thin diagonal ones, fill more.
    min_bbox_fill: float | None = 0.12
    off_table_fraction: float | None = 0.35
    max_lift_m: float | None = 0.06


PAPER_FILTERS = FilterConfig()


@dataclass(frozen=True, slots=True)
class Dropped:
    index: int
    reason: str


def robot_base_pixels(points_camera: np.ndarray, t_base_camera: Transform | None, radius_m: float | None
                      ) -> np.ndarray | None:
    """(H, W) bool: pixels whose camera point lies within ``radius_m`` of the robot base's z axis (None when
    the rig does not know where the robot is)."""
    if t_base_camera is None or radius_m is None:
        return None
    r = np.asarray(t_base_camera.rotation, dtype=np.float32)
    t = np.asarray(t_base_camera.translation_m, dtype=np.float32)
    xy = points_camera @ r[:2].T + t[:2]  # base-frame x, y of every pixel
    with np.errstate(invalid="ignore"):
        return np.asarray(np.hypot(xy[..., 0], xy[..., 1]) < radius_m)


def apply_filters(
    segments: list[Segment], config: FilterConfig | None = None, heights_m: np.ndarray | None = None,
    robot_px: np.ndarray | None = None, over_table: np.ndarray | None = None,
) -> tuple[list[Segment], list[Dropped]]:
    """Filter ``segments``; ``heights_m`` (H, W) above the support plane enables the plane and floating
    rules, ``robot_px`` (H, W, from :func:`robot_base_pixels`) the robot-base rule and ``over_table``
    (H, W: the point lies over the table's extent) the off-table rule."""
    cfg = config or PAPER_FILTERS
    dropped: list[Dropped] = []
    survivors: list[tuple[int, Segment]] = []
    for i, s in enumerate(segments):
        m = np.asarray(s.mask, dtype=bool)
        if robot_px is not None and heights_m is not None:
            on_robot = m & robot_px
            if on_robot.any():
                valid = int((m & np.isfinite(heights_m)).sum())
                if int(on_robot.sum()) >= cfg.robot_fraction * max(valid, 1):
                    dropped.append(Dropped(i, f"robot base: {int(on_robot.sum())} of its {valid} points lie "
                                              f"within {cfg.robot_base_radius_m} m of the base axis"))
                    continue
                m = m & ~on_robot
                s = replace(s, mask=m)
        area = int(m.sum())
        pct = 100.0 * area / m.size if m.size else 0.0
        reason = _single_reason(m, area, pct, cfg, heights_m)
        if not reason and over_table is not None and heights_m is not None and cfg.off_table_fraction is not None:
            off = off_table_share(m, over_table, heights_m)
            if off > cfg.off_table_fraction:
                reason = f"off the table: {off:.0%} of its points lie outside the table's extent"
        if reason:
            dropped.append(Dropped(i, reason))
            continue
        if cfg.large_area_pct is not None and pct > cfg.large_area_pct and s.kind_hint is None:
            s = replace(s, kind_hint="robot")
        survivors.append((i, s if s.mask.dtype == bool else replace(s, mask=m)))
    pairs = _dedupe(survivors, cfg, dropped)
    if heights_m is not None and cfg.max_lift_m is not None and pairs:
        floating = dict(unsupported([s.mask for _, s in pairs], heights_m, cfg.max_lift_m))
        for j, lift in floating.items():
            dropped.append(Dropped(pairs[j][0], f"floating: its lowest points are {lift * 100:.0f} cm above the "
                                                "table and it touches nothing that stands on it"))
        pairs = [p for j, p in enumerate(pairs) if j not in floating]
    kept = [s for _, s in pairs]
    for d in dropped:
        log.info("filter: dropped mask %d: %s", d.index, d.reason)
    return kept, dropped


def _sparse_reason(m: np.ndarray, area: int, cfg: FilterConfig) -> str:
    if cfg.min_bbox_fill is None or area == 0:
        return ""
    ys, xs = np.nonzero(m)
    box = int((xs.max() - xs.min() + 1) * (ys.max() - ys.min() + 1))
    fill = area / box
    return f"scattered: fills {fill:.0%} of its bounding box (< {cfg.min_bbox_fill:.0%})" if fill < cfg.min_bbox_fill else ""


def _single_reason(m: np.ndarray, area: int, pct: float, cfg: FilterConfig, heights_m: np.ndarray | None) -> str:
    if area == 0:
        return "empty mask"
    sparse = _sparse_reason(m, area, cfg)
    if sparse:
        return sparse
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


def _dedupe(items: list[tuple[int, Segment]], cfg: FilterConfig, dropped: list[Dropped]
            ) -> list[tuple[int, Segment]]:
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
    final: list[tuple[int, Segment]] = []
    for i, s in kept:  # carving can leave a container as a few scattered pixels
        area = int(s.mask.sum())
        reason = "empty after carving" if area == 0 else _sparse_reason(s.mask, area, cfg)
        if reason:
            dropped.append(Dropped(i, reason))
        else:
            final.append((i, s))
    final.sort(key=lambda t: t[0])
    return final
