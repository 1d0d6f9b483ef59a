"""Match the objects of a scene to the references of a frame, in two ways.

``paper``: the paper's rule. Every non-ignored prediction whose normalised tag equals a reference name is
matched to it, so duplicates all count; with several references of one name (never in the paper's data,
common in synthetic scenes) the nearest one in pixels is taken. ``one-to-one``: per name, a Hungarian
assignment on pixel distance between same-tag predictions and references; leftover predictions are
duplicates, leftover references are missed.

The output is one :class:`ObjectRow` per prediction and per missed reference, so outliers can be read.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from plantorv.evaluation.reference import FrameReference, ReferenceObject
from plantorv.evaluation.tags import TagRules
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.scene import Scene, SceneObject

MatchMode = Literal["paper", "one-to-one"]
MATCH_MODES: tuple[MatchMode, ...] = ("paper", "one-to-one")
Status = Literal["matched", "duplicate", "extra", "ignored", "missed"]


@dataclass(frozen=True, slots=True)
class Prediction:
    """What the metrics read of one scene object."""

    id: str
    tag: str
    center_px: tuple[float, float]  # bbox centre (x + w/2, y + h/2), the paper's localisation point
    depth_mm: float | None = None
    grasp_px: tuple[float, float] | None = None
    grasp_depth_mm: float | None = None

    @classmethod
    def from_object(cls, o: SceneObject) -> Prediction:
        return cls(
            id=o.id,
            tag=o.tag,
            center_px=o.bbox_center,
            depth_mm=o.depth_mm,
            grasp_px=o.grasp_px,
            grasp_depth_mm=o.grasp_depth_mm,
        )


def predictions_of(scene: Scene) -> list[Prediction]:
    return [Prediction.from_object(o) for o in scene.objects]


def valid_depth(v: float | None) -> bool:
    return v is not None and math.isfinite(v) and v > 0


@dataclass(frozen=True, slots=True)
class ObjectRow:
    frame_id: int
    mode: MatchMode
    status: Status
    pred_id: str | None = None
    pred_tag: str | None = None
    tag: str | None = None  # normalised tag (or normalised reference name for a missed row)
    ref_name: str | None = None
    marker_id: int | None = None
    pred_px: tuple[float, float] | None = None
    ref_px: tuple[float, float] | None = None
    position_error_px: float | None = None
    localized: bool = False  # counted in the position error (robot base is not)
    pred_depth_mm: float | None = None
    ref_depth_mm: float | None = None
    depth_error_mm: float | None = None  # signed, prediction − reference
    position_error_mm: float | None = None  # 3-D: bbox centre and reference pixel deprojected at their depths
    grasp_error_px: float | None = None
    grasp_depth_error_mm: float | None = None


@dataclass(frozen=True, slots=True)
class FrameMatch:
    frame_id: int
    mode: MatchMode
    rows: tuple[ObjectRow, ...]
    ref_names: frozenset[str]
    pred_names: frozenset[str]  # normalised, non-ignored
    n_refs: int
    n_preds: int  # non-ignored predictions
    notes: tuple[str, ...] = field(default=())

    @property
    def detected(self) -> frozenset[str]:
        return self.ref_names & self.pred_names

    @property
    def missed(self) -> frozenset[str]:
        return self.ref_names - self.pred_names

    @property
    def extra(self) -> frozenset[str]:
        return self.pred_names - self.ref_names

    @property
    def recall(self) -> float:
        """The paper's per-scene set recall; 0 when the reference is empty, as in the paper."""
        return len(self.detected) / len(self.ref_names) if self.ref_names else 0.0

    @property
    def precision(self) -> float | None:
        """Set precision over the distinct predicted names; ``None`` without predictions."""
        return len(self.detected) / len(self.pred_names) if self.pred_names else None

    def count(self, status: Status) -> int:
        return sum(1 for r in self.rows if r.status == status)


def _dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def _point_error_mm(camera: CameraIntrinsics | None, p: Prediction, ref: ReferenceObject) -> float | None:
    """The paper's metric position error: both pixels deprojected at their own depths."""
    if camera is None or not (valid_depth(p.depth_mm) and valid_depth(ref.depth_mm)):
        return None
    uv = np.array([p.center_px, ref.ref_px], dtype=np.float64)
    pts = camera.deproject(uv, np.array([p.depth_mm, ref.depth_mm], dtype=np.float64) / 1000.0)
    err = float(np.linalg.norm(pts[0] - pts[1]) * 1000.0)
    return err if math.isfinite(err) else None


def _pair_row(frame_id: int, mode: MatchMode, p: Prediction, tag: str, ref: ReferenceObject, rules: TagRules,
              camera: CameraIntrinsics | None = None) -> ObjectRow:
    depth_err = p.depth_mm - ref.depth_mm if valid_depth(p.depth_mm) and valid_depth(ref.depth_mm) else None  # type: ignore[operator]
    grasp_err = _dist(p.grasp_px, ref.ref_px) if p.grasp_px is not None else None
    grasp_depth_err = (
        p.grasp_depth_mm - ref.depth_mm  # type: ignore[operator]
        if valid_depth(p.grasp_depth_mm) and valid_depth(ref.depth_mm)
        else None
    )
    localized = rules.counts_for_localization(ref.name)
    return ObjectRow(
        frame_id=frame_id,
        mode=mode,
        status="matched",
        pred_id=p.id,
        pred_tag=p.tag,
        tag=tag,
        ref_name=ref.name,
        marker_id=ref.marker_id,
        pred_px=p.center_px,
        ref_px=ref.ref_px,
        position_error_px=_dist(p.center_px, ref.ref_px),
        localized=localized,
        pred_depth_mm=p.depth_mm,
        ref_depth_mm=ref.depth_mm,
        depth_error_mm=depth_err,
        position_error_mm=_point_error_mm(camera, p, ref) if localized else None,
        grasp_error_px=grasp_err if localized else None,
        grasp_depth_error_mm=grasp_depth_err,
    )


def _lone_row(frame_id: int, mode: MatchMode, status: Status, p: Prediction, tag: str) -> ObjectRow:
    return ObjectRow(frame_id=frame_id, mode=mode, status=status, pred_id=p.id, pred_tag=p.tag, tag=tag,
                     pred_px=p.center_px, pred_depth_mm=p.depth_mm)


def _missed_row(frame_id: int, mode: MatchMode, ref: ReferenceObject, rules: TagRules) -> ObjectRow:
    return ObjectRow(frame_id=frame_id, mode=mode, status="missed", tag=rules.normalize(ref.name), ref_name=ref.name,
                     marker_id=ref.marker_id, ref_px=ref.ref_px, ref_depth_mm=ref.depth_mm)


def _assign(preds: Sequence[Prediction], refs: Sequence[ReferenceObject]) -> list[tuple[int, int]]:
    """Minimum total pixel distance one-to-one pairs (indices into preds, refs)."""
    from scipy.optimize import linear_sum_assignment

    cost = np.array([[_dist(p.center_px, r.ref_px) for r in refs] for p in preds], dtype=np.float64)
    rows, cols = linear_sum_assignment(cost)
    return sorted(zip(rows.tolist(), cols.tolist(), strict=True))


def match_frame(
    frame_id: int,
    predictions: Iterable[Prediction],
    reference: FrameReference,
    rules: TagRules,
    mode: MatchMode = "paper",
    camera: CameraIntrinsics | None = None,
) -> FrameMatch:
    """Match one frame; with ``camera`` (the colour camera) the 3-D position error is filled in too."""
    preds = list(predictions)
    refs_by_name: dict[str, list[ReferenceObject]] = {}
    for ref in reference.objects:
        refs_by_name.setdefault(rules.normalize(ref.name), []).append(ref)
    rows: list[ObjectRow] = []
    considered: dict[str, list[Prediction]] = {}
    for p in preds:
        tag = rules.normalize(p.tag)
        if tag in rules.ignored:
            rows.append(_lone_row(frame_id, mode, "ignored", p, tag))
        elif tag not in refs_by_name:
            rows.append(_lone_row(frame_id, mode, "extra", p, tag))
        else:
            considered.setdefault(tag, []).append(p)
    for name, refs in refs_by_name.items():
        group = considered.get(name, [])
        if mode == "paper":
            for p in group:
                nearest = min(refs, key=lambda r, p=p: _dist(p.center_px, r.ref_px))  # type: ignore[misc]
                rows.append(_pair_row(frame_id, mode, p, name, nearest, rules, camera))
            if not group:
                rows.extend(_missed_row(frame_id, mode, r, rules) for r in refs)
            continue
        pairs = _assign(group, refs) if group else []
        used_p = {i for i, _ in pairs}
        used_r = {j for _, j in pairs}
        rows.extend(_pair_row(frame_id, mode, group[i], name, refs[j], rules, camera) for i, j in pairs)
        rows.extend(_lone_row(frame_id, mode, "duplicate", p, name) for i, p in enumerate(group) if i not in used_p)
        rows.extend(_missed_row(frame_id, mode, r, rules) for j, r in enumerate(refs) if j not in used_r)
    pred_names = frozenset(rules.normalize(p.tag) for p in preds if not rules.is_ignored(p.tag))
    return FrameMatch(
        frame_id=frame_id,
        mode=mode,
        rows=tuple(rows),
        ref_names=frozenset(refs_by_name),
        pred_names=pred_names,
        n_refs=len(reference.objects),
        n_preds=sum(1 for p in preds if not rules.is_ignored(p.tag)),
        notes=reference.notes,
    )
