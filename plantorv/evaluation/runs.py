"""Run one pipeline configuration over the frames of a dataset, caching each frame's scene.

Results folder of a run (``OUT/runs/<slug>/``)::

    config.json                 the configuration (a folder made with another one is never mixed)
    scenes/scene_<N>.json       the pipeline's scene for frame N (+ scene_<N>.meta.json: input digest)
    <reference>/frames.csv      per frame: scored or skipped, and why (reference: aruco | ground-truth)
    <reference>/objects.csv     per object and matching mode: status, errors (for outliers)
    <reference>/summary.json    RunSummary: metrics, scored and skipped frames

A cached scene is reused only when its frame's input files still have the recorded digest. Every
per-frame problem (missing depth, perception failure, no reference) skips that frame with a reason.
"""

from __future__ import annotations

import csv
import io
import json
import shutil
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path

from plantorv.errors import PlantorvError
from plantorv.evaluation.matching import FrameMatch, ObjectRow, match_frame, predictions_of
from plantorv.evaluation.metrics import aggregate
from plantorv.evaluation.reference import FrameReference
from plantorv.evaluation.runconfig import (
    ReferenceChoice,
    RunConfig,
    RunSummary,
    SkippedFrame,
    digest_files,
    load_config,
)
from plantorv.evaluation.tags import TagRules
from plantorv.io.atomic import write_text_atomic
from plantorv.io.dataset import frame_paths
from plantorv.io.framefile import load_frame
from plantorv.io.scenefile import load_scene, save_scene
from plantorv.logs import get_logger
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.model.scene import Scene

log = get_logger("evaluation")

Perceiver = Callable[[RGBDFrame], Scene]
FrameCallback = Callable[[int], None]


@dataclass(frozen=True, slots=True)
class RunResult:
    summary: RunSummary
    folder: Path
    paper: tuple[FrameMatch, ...]
    one_to_one: tuple[FrameMatch, ...]


def run_folder(out: Path, config: RunConfig) -> Path:
    return out / "runs" / config.slug()


def _conflict(folder: Path, config: RunConfig) -> str | None:
    cfg_file = folder / "config.json"
    if not cfg_file.exists():
        return None
    recorded = load_config(cfg_file)
    if recorded is None:
        return f"results folder {folder} has an unreadable config.json"
    diff = config.differences(recorded)
    if not diff:
        return None
    return (f"results folder {folder} was made with another configuration (differs in: {', '.join(diff)}); "
            "pass --overwrite or choose another --out")


def _cached_scene(scene_file: Path, meta_file: Path, digest: str) -> Scene | None:
    if not scene_file.exists() or not meta_file.exists():
        return None
    try:
        meta = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if meta.get("input_digest") != digest:
        return None
    try:
        return load_scene(scene_file)
    except PlantorvError:
        return None


def _rows_csv(rows: Sequence[ObjectRow]) -> str:
    """One line per row; pixel pairs become ``<name>_u`` and ``<name>_v`` columns."""
    names = [f.name for f in fields(ObjectRow)]
    pairs = {"pred_px", "ref_px"}
    header: list[str] = []
    for n in names:
        header += [f"{n[:-3]}_u", f"{n[:-3]}_v"] if n in pairs else [n]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        out: list[object] = []
        for n in names:
            v = getattr(r, n)
            if n in pairs:
                out += ["", ""] if v is None else [f"{v[0]:.2f}", f"{v[1]:.2f}"]
            elif isinstance(v, float):
                out.append(f"{v:.3f}")
            else:
                out.append("" if v is None else v)
        w.writerow(out)
    return buf.getvalue()


def _frames_csv(frames: Sequence[int], scored: Mapping[int, FrameMatch], skipped: Mapping[int, str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["frame", "status", "recall", "references", "predictions", "reason"])
    for f in frames:
        if f in scored:
            m = scored[f]
            w.writerow([f, "scored", f"{m.recall:.4f}", m.n_refs, m.n_preds, "; ".join(m.notes)])
        else:
            w.writerow([f, "skipped", "", "", "", skipped.get(f, "")])
    return buf.getvalue()


def run_config(
    config: RunConfig,
    *,
    out: Path,
    rig: RGBDRig,
    frames: Sequence[int],
    references: Mapping[int, FrameReference | str],
    reference_kind: ReferenceChoice,
    rules: TagRules,
    perceiver: Callable[[], Perceiver],
    overwrite: bool = False,
    on_frame: FrameCallback | None = None,
) -> RunResult:
    """Score one configuration. ``perceiver`` builds the pipeline; it is called only when a frame has no
    valid cached scene, so a fully cached run never loads a backend.

    ``references`` maps a frame to its reference or to the reason it has none.
    """
    t0 = time.perf_counter()
    folder = run_folder(out, config)
    skipped: dict[int, str] = {}
    conflict = _conflict(folder, config)
    if conflict and overwrite:
        shutil.rmtree(folder)
        conflict = None
    scored_paper: dict[int, FrameMatch] = {}
    scored_one: dict[int, FrameMatch] = {}
    live: Perceiver | None = None
    if conflict:
        log.info("%s", conflict)
        skipped = dict.fromkeys(frames, conflict)
        for _ in frames:
            if on_frame:
                on_frame(1)
    else:
        folder.mkdir(parents=True, exist_ok=True)
        write_text_atomic(folder / "config.json", config.model_dump_json(indent=2) + "\n")
        scenes = folder / "scenes"
        for f in frames:
            try:
                ref = references.get(f, "no reference for this frame")
                if isinstance(ref, str):
                    skipped[f] = f"reference: {ref}"
                    continue
                paths = frame_paths(config.dataset, f)
                for p, what in ((paths.rgb, "colour"), (paths.depth, "depth")):
                    if not p.is_file():
                        raise PlantorvError(f"{what} image missing: {p}")
                digest = digest_files(paths.rgb, paths.depth)
                scene_file, meta_file = scenes / f"scene_{f}.json", scenes / f"scene_{f}.meta.json"
                scene = _cached_scene(scene_file, meta_file, digest)
                if scene is None:
                    if live is None:
                        live = perceiver()
                    frame = load_frame(paths.rgb, paths.depth, rig)
                    scene = live(frame)
                    save_scene(scene, scene_file)
                    write_text_atomic(meta_file, json.dumps({"input_digest": digest, "frame": f}) + "\n")
                preds = predictions_of(scene)
                scored_paper[f] = match_frame(f, preds, ref, rules, "paper", rig.color)
                scored_one[f] = match_frame(f, preds, ref, rules, "one-to-one", rig.color)
            except PlantorvError as exc:
                # Per-frame problems are logged at info: the run summary reports every one of them, and
                # stderr must stay a single line when nothing can be scored.
                skipped[f] = exc.one_line()
                log.info("frame %d skipped: %s", f, exc.one_line())
            except Exception as exc:  # noqa: BLE001 - a backend bug on one frame must not end a long run
                skipped[f] = f"internal error: {type(exc).__name__}: {' '.join(str(exc).split())}"
                log.info("frame %d skipped: %s", f, skipped[f], exc_info=log.isEnabledFor(10))
            finally:
                if on_frame:
                    on_frame(1)
        close = getattr(live, "close", None)
        if callable(close):
            close()
    order = [f for f in frames if f in scored_paper]
    paper = tuple(scored_paper[f] for f in order)
    one = tuple(scored_one[f] for f in order)
    summary = RunSummary(
        config=config,
        reference=reference_kind,
        frames_requested=tuple(frames),
        frames_scored=tuple(order),
        skipped=tuple(SkippedFrame(frame_id=f, reason=r) for f, r in sorted(skipped.items())),
        metrics=aggregate(paper, one) if paper else None,
        seconds=time.perf_counter() - t0,
    )
    scores = folder / reference_kind  # scenes are shared by both kinds of reference, scores are not
    if not conflict:
        write_text_atomic(scores / "frames.csv", _frames_csv(frames, scored_paper, skipped))
        write_text_atomic(scores / "objects.csv", _rows_csv([r for m in (*paper, *one) for r in m.rows]))
        write_text_atomic(scores / "summary.json", summary.model_dump_json(indent=2) + "\n")
    return RunResult(summary=summary, folder=scores, paper=paper, one_to_one=one)


def previous_summaries(out: Path) -> list[RunSummary]:
    """Every readable ``summary.json`` under ``out/runs``."""
    found = []
    for f in sorted((out / "runs").glob("*/*/summary.json")):
        try:
            found.append(RunSummary.model_validate_json(f.read_text(encoding="utf-8")))
        except (OSError, ValueError):
            log.warning("ignoring unreadable %s", f)
    return found
