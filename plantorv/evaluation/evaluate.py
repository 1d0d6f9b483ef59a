"""One ``plantorv evaluate`` invocation: plan the runs, build references, score every run, write tables.

Runs are the product of the requested segmenters × annotators × depth sources × depth methods; the
depth-method ablation adds both methods for every depth source, and ``--baseline vlm-only`` adds one
VLM-only run (Table I). Tables are built from every run in the results folder that was scored on the
same dataset, reference kind and frames, so several invocations into one folder add up to one table.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from plantorv.errors import EvaluationError, InputError
from plantorv.evaluation.markers import MarkerConfig, marker_config_for_dataset
from plantorv.evaluation.reference import FrameReference
from plantorv.evaluation.referencing import Agreement, agreement, build_references, write_agreement
from plantorv.evaluation.runconfig import ReferenceChoice, RunConfig, RunSummary, digest_text
from plantorv.evaluation.runs import Perceiver, RunResult, previous_summaries, run_config
from plantorv.evaluation.tables import Table, build_tables, write_tables
from plantorv.io.atomic import write_text_atomic
from plantorv.io.dataset import RIG_FILE, frame_indices, frame_paths
from plantorv.io.rigfile import load_rig
from plantorv.model.rig import RGBDRig

DEPTH_METHODS = ("mask-median", "bbox-center")
LABELS_FILE = "labels.txt"
PerceiverFactory = Callable[[RunConfig, RGBDRig], Callable[[], Perceiver]]
Progress = Callable[[str, int], Callable[[int], None]]  # (task description, total) → advance


@dataclass(frozen=True)
class EvaluationRequest:
    dataset: Path
    out: Path
    segmenters: Sequence[str]
    annotators: Sequence[str]
    depth_sources: Sequence[str]
    depth_methods: Sequence[str] = ("mask-median",)
    frames: Sequence[int] | None = None
    reference: ReferenceChoice = "aruco"
    baseline: str | None = None  # "vlm-only"
    ablation: str | None = None  # "depth-method"
    markers: str | None = None  # marker map override (path or preset)
    rig: str | None = None  # rig override (path or preset)
    labels: Path | None = None
    options: dict[str, str] = field(default_factory=dict)  # model, endpoint, model_dir... (recorded per run)
    overwrite: bool = False


@dataclass(frozen=True)
class EvaluationReport:
    results: tuple[RunResult, ...]
    tables: tuple[Table, ...]
    written: tuple[Path, ...]
    references: dict[int, FrameReference | str]
    agreement: Agreement | None

    @property
    def scored(self) -> int:
        return sum(len(r.summary.frames_scored) for r in self.results)


def read_labels(path: Path) -> tuple[str, ...]:
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read label file: {exc}", source=path) from exc
    labels = tuple(s.strip() for s in lines if s.strip() and not s.lstrip().startswith("#"))
    if not labels:
        raise InputError("label file is empty; give one label per line", source=path)
    return labels


def plan_runs(req: EvaluationRequest, rig_digest: str, labels: tuple[str, ...] | None) -> list[RunConfig]:
    for m in req.depth_methods:
        if m not in DEPTH_METHODS:
            raise InputError(f"unknown depth method {m!r}; choose one of: {', '.join(DEPTH_METHODS)}", field="--depth-method")
    if req.baseline not in (None, "vlm-only"):
        raise InputError(f"unknown baseline {req.baseline!r}; the only baseline is vlm-only", field="--baseline")
    if req.ablation not in (None, "depth-method"):
        raise InputError(f"unknown ablation {req.ablation!r}; the only ablation is depth-method", field="--ablation")
    methods = DEPTH_METHODS if req.ablation == "depth-method" else tuple(dict.fromkeys(req.depth_methods))
    common = {"dataset": str(req.dataset.resolve()), "labels": labels, "options": dict(req.options), "rig": rig_digest}
    configs = [
        RunConfig(segmenter=s, annotator=a, depth_source=d, depth_method=m, **common)  # type: ignore[arg-type]
        for s in dict.fromkeys(req.segmenters)
        for a in dict.fromkeys(req.annotators)
        if a != "vlm-only"
        for d in dict.fromkeys(req.depth_sources)
        for m in methods
    ]
    if req.baseline == "vlm-only" or "vlm-only" in req.annotators:
        configs.append(RunConfig(segmenter="none", annotator="vlm-only", depth_source="vlm", depth_method="vlm", **common))  # type: ignore[arg-type]
    return configs


def _frames(req: EvaluationRequest) -> list[int]:
    present = frame_indices(req.dataset)
    if req.frames is None:
        if not present:
            raise InputError("dataset has no frames in rgb/ (expected rgb/rgb_dataset_<N>.png)", source=req.dataset)
        return present
    return list(req.frames)


def _rig(req: EvaluationRequest) -> tuple[RGBDRig, str]:
    spec = req.rig if req.rig is not None else req.dataset / RIG_FILE
    if req.rig is None and not Path(spec).is_file():
        raise InputError(f"dataset has no {RIG_FILE}; pass --rig FILE or a preset such as femto-mega", source=req.dataset)
    rig = load_rig(spec)
    return rig, digest_text(rig.model_dump_json())


def _labels(req: EvaluationRequest) -> tuple[str, ...] | None:
    if req.labels is not None:
        return read_labels(req.labels)
    local = req.dataset / LABELS_FILE
    return read_labels(local) if local.is_file() else None


def _comparable(s: RunSummary, req: EvaluationRequest, frames: Sequence[int]) -> bool:
    return (s.config.dataset == str(req.dataset.resolve()) and s.reference == req.reference
            and tuple(s.frames_requested) == tuple(frames))


def evaluate(
    req: EvaluationRequest,
    perceiver_factory: PerceiverFactory,
    progress: Progress | None = None,
) -> EvaluationReport:
    if not req.dataset.is_dir():
        raise InputError("dataset folder not found", source=req.dataset)
    frames = _frames(req)
    rig, rig_digest = _rig(req)
    labels = _labels(req)
    configs = plan_runs(req, rig_digest, labels)
    markers: MarkerConfig = marker_config_for_dataset(req.dataset, req.markers)
    tick = progress("references", len(frames)) if progress else None
    refs = build_references(req.dataset, frames, req.reference, camera=rig.color, markers=markers, out=req.out, on_frame=tick)
    check: Agreement | None = None
    if req.reference == "aruco" and any(frame_paths(req.dataset, f).ground_truth.is_file() for f in frames):
        truth = build_references(req.dataset, frames, "ground-truth", camera=rig.color, markers=markers, out=req.out)
        check = agreement(refs, truth)
        write_agreement(check, req.out / "references" / "aruco_vs_ground_truth.csv")
    results = []
    for cfg in configs:
        tick = progress(cfg.slug(), len(frames)) if progress else None
        results.append(
            run_config(cfg, out=req.out, rig=rig, frames=frames, references=refs, reference_kind=req.reference,
                       rules=markers.tags, perceiver=perceiver_factory(cfg, rig), overwrite=req.overwrite, on_frame=tick)
        )
    if not any(r.summary.frames_scored for r in results):
        first = next((s.reason for r in results for s in r.summary.skipped), "no frames")
        n = sum(len(r.summary.skipped) for r in results)
        hint = ""
        if req.reference == "aruco" and all(isinstance(r, str) for r in refs.values()) and any(
            frame_paths(req.dataset, f).ground_truth.is_file() for f in frames
        ):
            hint = "; the dataset has ground truth: try --reference ground-truth"
        raise EvaluationError(f"no frame could be scored ({n} skipped); first reason: {first}{hint}")
    mine = {r.summary.config.slug() for r in results}
    earlier = [s for s in previous_summaries(req.out) if s.config.slug() not in mine and _comparable(s, req, frames)]
    summaries = [*earlier, *(r.summary for r in results)]
    tables = build_tables(summaries)
    written = write_tables(tables, req.out / "tables")
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["run", "frame", "reason"])
    w.writerows([r.summary.config.slug(), s.frame_id, s.reason] for r in results for s in r.summary.skipped)
    written.append(write_text_atomic(req.out / "skipped.csv", buf.getvalue()))
    return EvaluationReport(tuple(results), tuple(tables), tuple(written), refs, check)
