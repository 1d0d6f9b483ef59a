"""The paper's Tables I–III (and one extended table of every metric) as CSV, markdown and LaTeX.

Table I: VLM-only baseline runs (model | recall | position median, RMSE [px] | depth median, RMSE [mm]).
Table II: pipeline runs (segmentation | annotation | the same five numbers), mask-median runs only, as
in the paper; a depth source other than the sensor is named after the annotation.
Table III: depth-method ablation: per (segmentation, annotation), for each depth source, median and
RMSE of the depth error under mask-median and under bbox-center.
The markdown and LaTeX follow the paper's layout; the CSV files carry the same rows with plain headers.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from plantorv.evaluation.metrics import ErrorStats
from plantorv.evaluation.runconfig import RunSummary
from plantorv.io.atomic import write_text_atomic

DEPTH_SOURCE_LABELS = {"sensor": "RGB-D", "onnx-mono": "Mono", "ground-truth": "GT"}
METHOD_LABELS = {"mask-median": "Mask median", "bbox-center": "BBox center"}
DASH = "–"


@dataclass(frozen=True, slots=True)
class Table:
    key: str  # file stem: table_I, table_II, ...
    title: str
    columns: tuple[str, ...]  # flat header (CSV, markdown)
    rows: tuple[tuple[str, ...], ...]
    latex_header: str  # the paper's multi-row header, LaTeX
    latex_spec: str
    caption: str


def _num(v: float | None, digits: int = 1) -> str:
    return DASH if v is None else f"{v:.{digits}f}"


def _pct(v: float | None) -> str:
    return DASH if v is None else f"{100.0 * v:.1f}"


def _med(s: ErrorStats | None) -> str:
    return _num(s.median if s else None)


def _rmse(s: ErrorStats | None) -> str:
    return _num(s.rmse if s else None)


def _model_label(r: RunSummary) -> str:
    return r.config.model or r.config.annotator


def _annotation_label(r: RunSummary) -> str:
    label = r.config.annotator + (f" ({r.config.model})" if r.config.model else "")
    if r.config.depth_source != "sensor":
        label += f" [{DEPTH_SOURCE_LABELS.get(r.config.depth_source, r.config.depth_source)}]"
    return label


def _five(r: RunSummary) -> tuple[str, ...]:
    m = r.metrics
    if m is None:
        return (DASH,) * 5
    return (_pct(m.recall), _med(m.paper.position_px), _rmse(m.paper.position_px), _med(m.paper.depth_mm), _rmse(m.paper.depth_mm))


_FIVE_LATEX = r"& {\sc Semantic Annotation} & \multicolumn{2}{c}{{\sc Position Error} [px]} & \multicolumn{2}{c}{{\sc Depth Error} [mm]} \\"


def table_one(runs: Sequence[RunSummary]) -> Table:
    rows = tuple((_model_label(r), *_five(r)) for r in runs if r.config.baseline)
    return Table(
        key="table_I",
        title="Table I: VLM-only baseline",
        columns=("Model", "Recall [%]", "Position median [px]", "Position RMSE [px]", "Depth median [mm]", "Depth RMSE [mm]"),
        rows=rows,
        latex_header="\n".join(
            [
                _FIVE_LATEX,
                r"{\sc Models} & {\sc Recall [\%]} & {\sc Median} & {\sc RMSE} & {\sc Median} & {\sc RMSE} \\",
            ]
        ),
        latex_spec="lccccc",
        caption="VLM-only baseline: one VLM call gives tags, boxes and depths.",
    )


def table_two(runs: Sequence[RunSummary]) -> Table:
    pipeline = [r for r in runs if not r.config.baseline]
    chosen = [r for r in pipeline if r.config.depth_method == "mask-median"] or pipeline
    rows = tuple((r.config.segmenter, _annotation_label(r), *_five(r)) for r in chosen)
    return Table(
        key="table_II",
        title="Table II: pipeline configurations",
        columns=("Segmentation", "Annotation", "Recall [%]", "Position median [px]", "Position RMSE [px]",
                 "Depth median [mm]", "Depth RMSE [mm]"),
        rows=rows,
        latex_header="\n".join(
            [
                r"\multicolumn{2}{c}{{\sc Tools}} & {\sc Semantic Annotation} & \multicolumn{2}{c}{{\sc Position Error}} & \multicolumn{2}{c}{{\sc Depth Error}} \\",
                r"{\sc Segmentation} & {\sc Annotation} & {\sc Recall [\%]} & {\sc Median} & {\sc RMSE} & {\sc Median} & {\sc RMSE} \\",
            ]
        ),
        latex_spec="llccccc",
        caption="Pipeline runs: semantic recall, image-space position error [px] and depth error [mm].",
    )


def _source_order(sources: set[str]) -> list[str]:
    return sorted(sources, key=lambda s: (s != "sensor", s))


def table_three(runs: Sequence[RunSummary]) -> Table:
    pipeline = [r for r in runs if not r.config.baseline and r.config.depth_method in METHOD_LABELS]
    sources = _source_order({r.config.depth_source for r in pipeline})
    keys: list[tuple[str, str]] = []
    cells: dict[tuple[str, str, str, str], RunSummary] = {}
    for r in pipeline:
        k = (r.config.segmenter, r.config.annotator + (f" ({r.config.model})" if r.config.model else ""))
        if k not in keys:
            keys.append(k)
        cells[(*k, r.config.depth_source, r.config.depth_method)] = r
    columns = ["Segmentation", "Annotation"]
    for s in sources:
        for method in METHOD_LABELS:
            label = f"{DEPTH_SOURCE_LABELS.get(s, s)} {METHOD_LABELS[method]}"
            columns += [f"{label} median [mm]", f"{label} RMSE [mm]"]
    rows = []
    for k in keys:
        row = list(k)
        for s in sources:
            for method in METHOD_LABELS:
                run = cells.get((*k, s, method))
                stats = run.metrics.paper.depth_mm if run is not None and run.metrics is not None else None
                row += [_med(stats), _rmse(stats)]
        rows.append(tuple(row))
    n = len(sources)
    top = " & ".join([r"\multicolumn{2}{c}{{\sc Tools}}"] + [rf"\multicolumn{{4}}{{c}}{{{{\sc {_tex(DEPTH_SOURCE_LABELS.get(s, s))}}}}}" for s in sources]) + r" \\"
    rule1 = " ".join(rf"\cmidrule(lr){{{3 + 4 * i}-{6 + 4 * i}}}" for i in range(n))
    mid = " & ".join(["", ""] + [rf"\multicolumn{{2}}{{c}}{{{{\sc {METHOD_LABELS[m]}}}}}" for _ in sources for m in METHOD_LABELS]) + r" \\"
    rule2 = " ".join(rf"\cmidrule(lr){{{3 + 2 * i}-{4 + 2 * i}}}" for i in range(2 * n))
    low = " & ".join([r"{\sc Segmentation}", r"{\sc Annotation}"] + [r"{\sc Median} & {\sc RMSE}"] * (2 * n)) + r" \\"
    return Table(
        key="table_III",
        title="Table III: depth-method ablation",
        columns=tuple(columns),
        rows=tuple(rows),
        latex_header="\n".join([top, rule1, mid, rule2, low]),
        latex_spec="ll" + "cccc" * n,
        caption="Depth ablation: mask-median against bounding-box-centre depth, median and RMSE [mm].",
    )


_EXTENDED: tuple[tuple[str, Callable[[RunSummary], str]], ...] = (
    ("run", lambda r: r.config.slug()),
    ("frames", lambda r: str(len(r.frames_scored))),
    ("skipped", lambda r: str(len(r.skipped))),
    ("recall [%]", lambda r: _pct(r.metrics.recall if r.metrics else None)),
    ("precision [%]", lambda r: _pct(r.metrics.precision if r.metrics else None)),
    ("recall 1:1 [%]", lambda r: _pct(r.metrics.recall_1to1 if r.metrics else None)),
    ("precision 1:1 [%]", lambda r: _pct(r.metrics.precision_1to1 if r.metrics else None)),
    ("pos median [px]", lambda r: _med(r.metrics.paper.position_px if r.metrics else None)),
    ("pos mean [px]", lambda r: _num(r.metrics.paper.position_px.mean if r.metrics and r.metrics.paper.position_px else None)),
    ("pos RMSE [px]", lambda r: _rmse(r.metrics.paper.position_px if r.metrics else None)),
    ("pos 1:1 median [px]", lambda r: _med(r.metrics.one_to_one.position_px if r.metrics else None)),
    ("pos 1:1 RMSE [px]", lambda r: _rmse(r.metrics.one_to_one.position_px if r.metrics else None)),
    ("pos 3-D median [mm]", lambda r: _med(r.metrics.paper.position_mm if r.metrics else None)),
    ("pos 3-D RMSE [mm]", lambda r: _rmse(r.metrics.paper.position_mm if r.metrics else None)),
    ("depth median [mm]", lambda r: _med(r.metrics.paper.depth_mm if r.metrics else None)),
    ("depth RMSE [mm]", lambda r: _rmse(r.metrics.paper.depth_mm if r.metrics else None)),
    ("depth coverage [%]", lambda r: _pct(r.metrics.paper.depth_coverage if r.metrics else None)),
    ("depth 1:1 median [mm]", lambda r: _med(r.metrics.one_to_one.depth_mm if r.metrics else None)),
    ("depth 1:1 RMSE [mm]", lambda r: _rmse(r.metrics.one_to_one.depth_mm if r.metrics else None)),
    ("grasp median [px]", lambda r: _med(r.metrics.one_to_one.grasp_px if r.metrics else None)),
    ("grasp RMSE [px]", lambda r: _rmse(r.metrics.one_to_one.grasp_px if r.metrics else None)),
    ("grasp depth median [mm]", lambda r: _med(r.metrics.one_to_one.grasp_depth_mm if r.metrics else None)),
    ("grasp depth RMSE [mm]", lambda r: _rmse(r.metrics.one_to_one.grasp_depth_mm if r.metrics else None)),
    ("missed", lambda r: str(r.metrics.one_to_one.missed) if r.metrics else DASH),
    ("extra", lambda r: str(r.metrics.one_to_one.extra) if r.metrics else DASH),
    ("duplicates", lambda r: str(r.metrics.one_to_one.duplicates) if r.metrics else DASH),
)


def table_extended(runs: Sequence[RunSummary]) -> Table:
    cols = tuple(c for c, _ in _EXTENDED)
    return Table(
        key="runs",
        title="Every run, every metric (paper matching unless marked 1:1)",
        columns=cols,
        rows=tuple(tuple(f(r) for _, f in _EXTENDED) for r in runs),
        latex_header=" & ".join(_tex(c) for c in cols) + r" \\",
        latex_spec="l" + "c" * (len(cols) - 1),
        caption="All metrics of every run.",
    )


def _tex(text: str) -> str:
    out = text
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"), ("$", r"\$")):
        out = out.replace(a, b)
    return out.replace(DASH, "--")


def to_csv(t: Table) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(t.columns)
    w.writerows(t.rows)
    return buf.getvalue()


def to_markdown(t: Table) -> str:
    lines = [f"**{t.title}**", "", "| " + " | ".join(t.columns) + " |", "|" + "|".join(["---"] * len(t.columns)) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in t.rows]
    return "\n".join(lines) + "\n"


def to_latex(t: Table) -> str:
    body = [" & ".join(_tex(c).ljust(12) for c in r) + r" \\" for r in t.rows]
    return "\n".join(
        [
            r"\begin{table*}[t]",
            r"    \centering",
            rf"    \caption{{{_tex(t.caption)}}}",
            rf"    \label{{tab:{t.key.replace('_', '')}}}",
            rf"    \begin{{tabular}}{{{t.latex_spec}}}",
            r"    \toprule",
            *("    " + ln for ln in t.latex_header.splitlines()),
            r"    \midrule",
            *("    " + ln for ln in body),
            r"    \bottomrule",
            r"    \end{tabular}",
            r"\end{table*}",
        ]
    ) + "\n"


def build_tables(runs: Sequence[RunSummary]) -> list[Table]:
    """The tables that have rows for these runs, plus the extended table."""
    tables = [table_one(runs), table_two(runs), table_three(runs)]
    out = [t for t in tables if t.rows]
    if not any(r.config.depth_method == "bbox-center" for r in runs):
        out = [t for t in out if t.key != "table_III"]  # an ablation needs both methods
    return [*out, table_extended(runs)]


def write_tables(tables: Sequence[Table], folder: str | Path) -> list[Path]:
    root = Path(folder)
    written = []
    for t in tables:
        written.append(write_text_atomic(root / f"{t.key}.csv", to_csv(t)))
        written.append(write_text_atomic(root / f"{t.key}.md", to_markdown(t)))
        written.append(write_text_atomic(root / f"{t.key}.tex", to_latex(t)))
    return written
