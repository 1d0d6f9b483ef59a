"""``plantorv evaluate DATASET_DIR``: score pipeline configurations the way the paper does (Tables I–III).

Example on the embedded synthetic world::

    plantorv sim render --scenes 151 --seed 1 --out synth
    plantorv evaluate synth --out results --ablation depth-method
    plantorv evaluate synth --out results --reference ground-truth

Each option that names a backend may be repeated; every combination is one run, cached per frame in
``RESULTS_DIR/runs/<run>/``. Tables are written to ``RESULTS_DIR/tables/`` as CSV, markdown and LaTeX.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from rich.console import Console

    from plantorv.evaluation.evaluate import EvaluationReport, EvaluationRequest


def register(app: typer.Typer) -> None:
    app.command(
        "evaluate",
        help="Run the pipeline over a dataset and score it against ArUco or ground-truth references "
        "(the paper's Tables I-III as CSV, markdown and LaTeX in RESULTS_DIR/tables).",
        epilog="Example: plantorv sim render --scenes 151 --seed 1 --out synth; "
        "plantorv evaluate synth --out results --ablation depth-method",
    )(evaluate)


def evaluate(
    dataset: Path = typer.Argument(..., help="Dataset folder: rgb/, depth/, rgb_aruco/ (and ground_truth/), rig.yaml."),
    segmenter: list[str] = typer.Option(None, "--segmenter", help="Segmenter backend (repeatable); default: the registry default."),
    annotator: list[str] = typer.Option(None, "--annotator", help="Annotator backend (repeatable)."),
    depth_source: list[str] = typer.Option(None, "--depth-source", help="Depth source backend (repeatable)."),
    depth_method: list[str] = typer.Option(None, "--depth-method", help="mask-median (default) or bbox-center (repeatable)."),
    frames: str = typer.Option(None, "--frames", help="Frames to score, e.g. 1-104 or 1,5,7-9; default: every frame in rgb/."),
    out: Path = typer.Option(Path("results"), "--out", "-o", help="Results folder (cached per frame; tables in tables/)."),
    reference: str = typer.Option("aruco", "--reference", help="aruco (marker images) or ground-truth (synthetic datasets)."),
    baseline: str = typer.Option(None, "--baseline", help="Add the VLM-only baseline run (Table I): vlm-only."),
    ablation: str = typer.Option(None, "--ablation", help="depth-method: every depth source under mask-median and bbox-center (Table III)."),
    markers: str = typer.Option(None, "--markers", help="Marker map YAML or preset (default: DATASET/aruco.yaml, else aruco-paper)."),
    rig: str = typer.Option(None, "--rig", help="Rig file or preset (default: DATASET/rig.yaml)."),
    labels: Path = typer.Option(None, "--labels", help="Closed label list, one per line (default: DATASET/labels.txt)."),
    model: str = typer.Option(None, "--model", help="Model name for VLM backends."),
    endpoint: str = typer.Option(None, "--endpoint", help="Base URL of a VLM or segmentation service."),
    api_key_env: str = typer.Option(None, "--api-key-env", help="Environment variable holding the API key."),
    model_dir: Path = typer.Option(None, "--model-dir", help="Folder of ONNX model files (sam-onnx, onnx-mono)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Discard a results folder made with another configuration."),
) -> None:
    from rich.console import Console

    from plantorv import registry
    from plantorv.errors import InputError
    from plantorv.evaluation.evaluate import EvaluationRequest
    from plantorv.evaluation.referencing import describe_agreement
    from plantorv.evaluation.tables import to_markdown
    from plantorv.io.dataset import parse_frame_range

    if reference not in ("aruco", "ground-truth"):
        raise InputError(f"unknown reference {reference!r}; choose aruco or ground-truth", field="--reference")
    for kind, chosen in (("segmenter", segmenter), ("annotator", annotator), ("depth", depth_source)):
        for name in chosen or ():
            registry.get_spec(kind, name)  # unknown names fail now, with the list of known ones
    options = {k: str(v) for k, v in (("model", model), ("endpoint", endpoint), ("api_key_env", api_key_env),
                                      ("model_dir", model_dir)) if v is not None}
    req = EvaluationRequest(
        dataset=dataset,
        out=out,
        segmenters=segmenter or [registry.default_name("segmenter")],
        annotators=annotator or [registry.default_name("annotator")],
        depth_sources=depth_source or [registry.default_name("depth")],
        depth_methods=depth_method or ["mask-median"],
        frames=parse_frame_range(frames) if frames else None,
        reference=reference,  # type: ignore[arg-type]
        baseline=baseline,
        ablation=ablation,
        markers=markers,
        rig=rig,
        labels=labels,
        options=options,
        overwrite=overwrite,
    )
    err = Console(stderr=True)
    report = _run_with_progress(req, err)
    console = Console(width=200, highlight=False, soft_wrap=True)
    for table in report.tables:
        console.print(to_markdown(table), markup=False)
    if report.agreement is not None:
        console.print(describe_agreement(report.agreement), markup=False)
    for r in report.results:
        s = r.summary
        line = f"{s.config.slug()}: {len(s.frames_scored)} scored, {len(s.skipped)} skipped"
        console.print(line, markup=False)
        for sk in s.skipped[:5]:
            console.print(f"  frame {sk.frame_id}: {sk.reason}", markup=False)
        if len(s.skipped) > 5:
            console.print(f"  ... {len(s.skipped) - 5} more in {r.folder / 'frames.csv'}", markup=False)
    notes = [(f, n) for f, ref in sorted(report.references.items()) if not isinstance(ref, str) for n in ref.notes]
    for f, n in notes[:5]:
        console.print(f"reference note, frame {f}: {n}", markup=False)
    if len(notes) > 5:
        console.print(f"  ... {len(notes) - 5} more reference notes in {req.out / 'references'}", markup=False)
    console.print(f"tables written to {req.out / 'tables'}", markup=False)


def _run_with_progress(req: EvaluationRequest, err: Console) -> EvaluationReport:
    """Run the evaluation with a progress bar per stage on stderr (only on a terminal)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from plantorv.evaluation.evaluate import evaluate as run_evaluation
    from plantorv.evaluation.perceivers import pipeline_perceiver

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err, transient=True, disable=not err.is_terminal) as bar:

        def task(description: str, total: int) -> Callable[[int], None]:
            tid = bar.add_task(description, total=total)
            return lambda n: bar.advance(tid, n)

        return run_evaluation(req, pipeline_perceiver, progress=task)
