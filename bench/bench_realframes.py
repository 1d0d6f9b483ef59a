"""Real RGB-D frames with hand-checked instance masks: the embedded default against the labels.

Reads ``index.json`` of a labelled-frames folder (layout: :mod:`plantorv.evaluation.labelled`), by default
``../shared/real-frames`` next to the repository, or the folder given with ``--real-frames DIR`` (also
``python -m bench --real-frames DIR``, or ``$PLANTORV_REAL_FRAMES``). Without one it says so and skips.
Per frame and in total (one-to-one matching at IoU ≥ 0.5, :mod:`plantorv.evaluation.instances`): object
recall, precision, objects predicted per object there, objects invented off the objects, frames with the
exact object count, and the seconds per frame (the whole ``perceive``, and its segmentation + grounding
part: table, segmenter, filters, grounding).

Targets (issue 13): recall ≥ 0.90, precision ≥ 0.90, ratio ≤ 1.1, invented ≤ 0.3 per frame, exact count on
≥ 2/3 of the frames; segmentation + grounding ≤ 1.0 s for 640×480.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from bench.common import Row

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_DIR = ROOT.parent / "shared" / "real-frames"
ENV = "PLANTORV_REAL_FRAMES"


def frames_dir() -> Path:
    return Path(os.environ[ENV]) if os.environ.get(ENV) else DEFAULT_DIR


def _segmentation_and_grounding(frame: object) -> float:
    """Seconds for table + segmenter + filters + grounding on ``frame`` (registration and annotation excluded)."""
    import numpy as np

    from plantorv.perception.base import FrameContext
    from plantorv.perception.filters import apply_filters
    from plantorv.perception.grounding import ground
    from plantorv.perception.pipeline import make_context
    from plantorv.perception.plane import heights
    from plantorv.perception.registration import register_frame
    from plantorv.perception.segmenters.geometric import GeometricSegmenter
    from plantorv.perception.surfaces import surface
    from plantorv.perception.table import fit_table

    depth = register_frame(frame).depth_m.copy()  # type: ignore[arg-type]
    depth[~(depth > 0)] = np.nan
    seg = GeometricSegmenter()
    t0 = time.perf_counter()
    ctx = make_context(frame, depth, None)  # type: ignore[arg-type]
    rig = frame.rig  # type: ignore[attr-defined]
    srf = surface(ctx.points_camera, rig.color.fx, float(np.nanmedian(depth)))
    table = fit_table(ctx.points_camera, rig.T_base_camera, srf=srf)
    over = table.over_table(ctx.points_camera)
    ctx = FrameContext(frame=frame, depth_m=depth, points_camera=ctx.points_camera,  # type: ignore[arg-type]
                       support_plane=table.plane, table=table, over_table=over, surface=srf)
    segments = seg.segment(ctx)
    kept, _ = apply_filters(segments, seg.default_filters, heights(ctx.points_camera, table.plane), None, over)
    ground(ctx, kept)
    return time.perf_counter() - t0


def run(quick: bool, root: Path | None = None) -> list[Row]:
    from plantorv.errors import PlantorvError
    from plantorv.evaluation.instances import InstanceScore, label_masks, score_instances, totals
    from plantorv.evaluation.labelled import INDEX_FILE, index_entries, load_labelled
    from plantorv.perception.pipeline import perceive

    base = root or frames_dir()
    if not (base / INDEX_FILE).is_file():
        print(f"real frames: no {base / INDEX_FILE}; skipped (point --real-frames at a labelled folder)",
              file=sys.stderr)
        return [Row("real frames", f"{base}", None, note="skipped: no index.json there")]
    entries = index_entries(base)
    print(f"real frames: {len(entries)} frames from {base}", file=sys.stderr)
    rows: list[Row] = []
    scores: list[InstanceScore] = []
    seg_times: list[float] = []
    for i, entry in enumerate(entries, start=1):
        try:
            lf = load_labelled(base, entry)
        except PlantorvError as exc:
            print(f"  [{i}/{len(entries)}] {exc.one_line()}", file=sys.stderr)
            rows.append(Row("real frames", str(entry.get("frame", i)), None, note=f"unreadable: {exc.one_line()}"))
            continue
        t0 = time.perf_counter()
        try:
            scene = perceive(lf.frame, source=lf.name)
            preds = [o.mask.decode() for o in scene.objects if o.mask is not None]
        except PlantorvError as exc:  # a frame the pipeline refuses counts as nothing found
            print(f"  [{i}/{len(entries)}] {lf.name}: {exc.one_line()}", file=sys.stderr)
            preds = []
        dt = time.perf_counter() - t0
        seg_s = _segmentation_and_grounding(lf.frame) if not quick else None
        if seg_s is not None:
            seg_times.append(seg_s)
        truth = label_masks(lf.truth) if lf.truth is not None else None
        s = score_instances(preds, truth, n_truth=lf.count)
        scores.append(s)
        c = lf.frame.rig.color
        note = (f"{c.width}x{c.height}; objects {s.n_pred}/{s.n_truth}" + (
            f", recall {s.recall:.2f}, precision {s.precision:.2f}, invented {s.invented}" if s.matched is not None else
            ", count only") + f", exact {'yes' if s.exact_count else 'no'}" + (
            f"; segmentation+grounding {seg_s:.2f} s" if seg_s is not None else ""))
        print(f"  [{i}/{len(entries)}] {lf.name}: {note}; {dt:.2f} s", file=sys.stderr)
        rows.append(Row("real frames", f"{lf.name} (perceive, embedded default)", dt, note=note))
    if scores:
        t = totals(scores)
        parts = [f"{t.frames} frames, {t.n_pred}/{t.n_truth} objects (ratio {t.ratio:.2f}, target <= 1.1)"]
        if t.recall is not None and t.precision is not None and t.invented_per_frame is not None:
            parts.append(f"recall {t.recall:.3f} (>= 0.90), precision {t.precision:.3f} (>= 0.90), "
                         f"invented {t.invented_per_frame:.2f}/frame (<= 0.3)")
        parts.append(f"exact count {t.exact_frames}/{t.frames} (>= 2/3)")
        mean_s = sum(r.ours_s or 0.0 for r in rows) / max(len(rows), 1)
        rows.append(Row("real frames", "total", mean_s, note="; ".join(parts)))
        if seg_times:
            seg_times.sort()
            rows.append(Row("real frames", "segmentation + grounding, median per frame", seg_times[len(seg_times) // 2],
                            note="target <= 1.0 s at 640x480 (the frames' size)"))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="bench.bench_realframes")
    ap.add_argument("--real-frames", type=Path, default=None, help="labelled-frames folder with index.json")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    for r in run(args.quick, args.real_frames):
        print(r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
