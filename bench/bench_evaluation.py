"""Evaluation on a freshly rendered synthetic dataset: Table II/III rows for the embedded backends, and
the ArUco reference extraction checked against the renderer's ground truth, side by side with the
paper's detector settings (OpenCV sub-pixel corners) on the same marker images.

Quick mode: 3 frames at half resolution. Full mode: 12 frames at 1920×1080.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from bench.common import Row


def _fmt(s: object, unit: str) -> str:
    if s is None:
        return "n/a"
    return f"median {s.median:.2f} {unit} RMSE {s.rmse:.2f} {unit}"  # type: ignore[attr-defined]


def _render(out: Path, frames: int, scale: float) -> None:
    from plantorv.sim.dataset import render_dataset
    from plantorv.sim.render import RenderSettings
    from plantorv.sim.rig import default_rig
    from plantorv.sim.scenes import random_world

    worlds = [(random_world(7, k), f"sim:random:7:{k}") for k in range(1, frames + 1)]
    render_dataset(out, worlds, default_rig(scale), RenderSettings(seed=7, marker_side_m=0.03 / scale))


def run(quick: bool) -> list[Row]:
    from plantorv.evaluation.evaluate import EvaluationRequest, evaluate
    from plantorv.evaluation.markers import marker_config_for_dataset
    from plantorv.evaluation.perceivers import pipeline_perceiver
    from plantorv.evaluation.referencing import agreement, build_references
    from plantorv.io.rigfile import load_rig

    n, scale = (3, 0.5) if quick else (12, 1.0)
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="plantorv-bench-eval-") as tmp:
        ds = Path(tmp) / "ds"
        _render(ds, n, scale)
        rig = load_rig(ds / "rig.yaml")
        frames = list(range(1, n + 1))
        markers = marker_config_for_dataset(ds)
        truth = build_references(ds, frames, "ground-truth", camera=rig.color, markers=markers)
        timed = {}
        for refinement in ("edges", "subpix"):
            cfg = markers.model_copy(update={"corner_refinement": refinement})
            t0 = time.perf_counter()
            refs = build_references(ds, frames, "aruco", camera=rig.color, markers=cfg)
            timed[refinement] = ((time.perf_counter() - t0) / n, agreement(refs, truth))
        (ours_s, ours), (peer_s, peer) = timed["edges"], timed["subpix"]
        rows.append(Row(
            "evaluation", f"ArUco references vs GT, {n} frames {rig.color.width}x{rig.color.height} (per frame)",
            ours_s, "OpenCV subpix corners (paper)", peer_s,
            f"depth {_fmt(ours.depth_mm, 'mm')} (peer {_fmt(peer.depth_mm, 'mm')}); marker centre "
            f"{_fmt(ours.center_px, 'px')} (peer {_fmt(peer.center_px, 'px')}); found {len(ours.rows)}/{ours.gt_objects}",
        ))
        for reference in ("aruco", "ground-truth"):
            # A results folder per reference, so the second run is timed on the pipeline, not the cache.
            req = EvaluationRequest(dataset=ds, out=Path(tmp) / f"res-{reference}", segmenters=["geometric"], annotators=["heuristic"],
                                    depth_sources=["sensor"], reference=reference, ablation="depth-method")  # type: ignore[arg-type]
            t0 = time.perf_counter()
            report = evaluate(req, pipeline_perceiver)
            per_frame = (time.perf_counter() - t0) / max(1, report.scored)
            for res in report.results:
                m = res.summary.metrics
                if m is None:
                    continue
                table = "II+III" if res.summary.config.depth_method == "mask-median" else "III"
                rows.append(Row(
                    "evaluation",
                    f"Table {table} geometric+heuristic sensor {res.summary.config.depth_method}, ref={reference}",
                    per_frame if res is report.results[0] else None, "", None,
                    f"recall {100 * m.recall:.1f}% (1:1 {100 * (m.recall_1to1 or 0):.1f}%, precision 1:1 "
                    f"{100 * (m.precision_1to1 or 0):.1f}%); pos {_fmt(m.paper.position_px, 'px')}; "
                    f"depth {_fmt(m.paper.depth_mm, 'mm')}; grasp {_fmt(m.one_to_one.grasp_px, 'px')}",
                ))
    return rows
