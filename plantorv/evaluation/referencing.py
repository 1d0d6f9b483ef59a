"""Build the references of a dataset's frames, and check ArUco references against ground truth.

``OUT/references/<kind>/ref_<N>.json`` is written for every frame that has one; a frame that cannot
have one (marker image missing, no world marker, bad ground-truth file) maps to the reason instead.
When a synthetic dataset has both, :func:`agreement` pairs each ArUco reference with the ground-truth
object of the same marker id (else the same name) and measures how far apart pixel and depth are —
the check that the reference extraction itself is right.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from plantorv.errors import PlantorvError
from plantorv.evaluation.aruco import MarkerDetector, extract_reference_file
from plantorv.evaluation.groundtruth import load_ground_truth
from plantorv.evaluation.markers import MarkerConfig
from plantorv.evaluation.metrics import ErrorStats, error_stats
from plantorv.evaluation.reference import FrameReference, load_reference, reference_filename, save_reference
from plantorv.evaluation.runconfig import ReferenceChoice, digest_files, digest_text
from plantorv.io.atomic import write_text_atomic
from plantorv.io.dataset import frame_paths
from plantorv.logs import get_logger
from plantorv.model.camera import CameraIntrinsics

log = get_logger("evaluation")


def build_references(
    dataset: Path,
    frames: Sequence[int],
    kind: ReferenceChoice,
    *,
    camera: CameraIntrinsics,
    markers: MarkerConfig,
    out: Path | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> dict[int, FrameReference | str]:
    """Reference (or the reason there is none) of each frame; written under ``out/references/<kind>``."""
    result: dict[int, FrameReference | str] = {}
    detectors: dict[str, MarkerDetector] = {}
    folder = out / "references" / kind if out is not None else None
    cam = markers.camera or camera
    for f in frames:
        paths = frame_paths(dataset, f)
        try:
            source = paths.rgb_aruco if kind == "aruco" else paths.ground_truth
            if not source.is_file():
                what = "marker image" if kind == "aruco" else "ground-truth file"
                raise PlantorvError(f"{what} missing: {source}")
            cfg = markers.for_frame(f)
            digest = digest_text(digest_files(source) + cfg.model_dump_json() + cam.model_dump_json())
            cached = _cached(folder, f, digest)
            if cached is not None:
                result[f] = cached
                continue
            if kind == "aruco":
                det = detectors.setdefault(cfg.dictionary + cfg.corner_refinement, MarkerDetector(cfg))
                ref = extract_reference_file(source, cam, cfg, f, detector=det)
            else:
                ref = load_ground_truth(source, f)
            ref = ref.model_copy(update={"input_digest": digest})
            if folder is not None:
                save_reference(ref, folder)
            result[f] = ref
        except PlantorvError as exc:
            result[f] = exc.one_line()
            log.info("frame %d has no %s reference: %s", f, kind, exc.one_line())
        finally:
            if on_frame:
                on_frame(1)
    return result


def _cached(folder: Path | None, frame_id: int, digest: str) -> FrameReference | None:
    """The reference written by an earlier run from the same input and settings, if any."""
    if folder is None:
        return None
    path = folder / reference_filename(frame_id)
    if not path.is_file():
        return None
    try:
        ref = load_reference(path)
    except PlantorvError:
        return None
    return ref if ref.input_digest == digest else None


@dataclass(frozen=True, slots=True)
class AgreementRow:
    frame_id: int
    name: str
    marker_id: int | None
    aruco_px: tuple[float, float]
    aruco_center_px: tuple[float, float] | None
    gt_px: tuple[float, float]
    box_error_px: float  # tag-box centre (the paper's reference pixel) vs ground truth
    center_error_px: float | None  # projected marker centre vs ground truth
    depth_error_mm: float | None  # ArUco − ground truth


@dataclass(frozen=True, slots=True)
class Agreement:
    rows: tuple[AgreementRow, ...]
    gt_objects: int  # ground-truth objects in the frames compared
    box_px: ErrorStats | None
    center_px: ErrorStats | None
    depth_mm: ErrorStats | None

    @property
    def detected(self) -> float | None:
        """Share of ground-truth objects that an ArUco reference was found for."""
        return len(self.rows) / self.gt_objects if self.gt_objects else None


def agreement(aruco: Mapping[int, FrameReference | str], truth: Mapping[int, FrameReference | str]) -> Agreement:
    rows: list[AgreementRow] = []
    n_gt = 0
    for f, a in sorted(aruco.items()):
        g = truth.get(f)
        if isinstance(a, str) or not isinstance(g, FrameReference):
            continue
        n_gt += len(g.objects)
        by_id = {o.marker_id: o for o in g.objects if o.marker_id is not None}
        by_name = {o.name: o for o in g.objects}
        for o in a.objects:
            gt = by_id.get(o.marker_id) if o.marker_id is not None else None
            gt = gt or by_name.get(o.name)
            if gt is None:
                continue
            center_err = math.dist(o.center_px, gt.ref_px) if o.center_px is not None else None
            depth_err = o.depth_mm - gt.depth_mm if o.depth_mm is not None and gt.depth_mm is not None else None
            rows.append(AgreementRow(f, o.name, o.marker_id, o.ref_px, o.center_px, gt.ref_px,
                                     math.dist(o.ref_px, gt.ref_px), center_err, depth_err))
    return Agreement(
        rows=tuple(rows),
        gt_objects=n_gt,
        box_px=error_stats([r.box_error_px for r in rows]),
        center_px=error_stats([r.center_error_px for r in rows if r.center_error_px is not None]),
        depth_mm=error_stats([r.depth_error_mm for r in rows if r.depth_error_mm is not None]),
    )


def write_agreement(a: Agreement, path: Path) -> Path:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "name", "marker_id", "aruco_u", "aruco_v", "gt_u", "gt_v", "box_error_px", "center_error_px", "depth_error_mm"])
    for r in a.rows:
        w.writerow([r.frame_id, r.name, r.marker_id, f"{r.aruco_px[0]:.2f}", f"{r.aruco_px[1]:.2f}", f"{r.gt_px[0]:.2f}",
                    f"{r.gt_px[1]:.2f}", f"{r.box_error_px:.3f}",
                    "" if r.center_error_px is None else f"{r.center_error_px:.3f}",
                    "" if r.depth_error_mm is None else f"{r.depth_error_mm:.3f}"])
    return write_text_atomic(path, buf.getvalue())


def describe_agreement(a: Agreement) -> str:
    def fmt(s: ErrorStats | None, unit: str) -> str:
        return "n/a" if s is None else f"median {s.median:.2f} {unit}, RMSE {s.rmse:.2f} {unit}, max {s.max:.2f} {unit}"

    found = "n/a" if a.detected is None else f"{100 * a.detected:.1f} %"
    return (f"ArUco vs ground truth over {len(a.rows)} objects (found {found} of {a.gt_objects}): "
            f"tag-box centre {fmt(a.box_px, 'px')}; marker centre {fmt(a.center_px, 'px')}; depth {fmt(a.depth_mm, 'mm')}")
