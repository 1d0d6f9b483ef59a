"""Table rendering against golden fragments in the paper's layout."""

from __future__ import annotations

from plantorv.evaluation.matching import Prediction, match_frame
from plantorv.evaluation.metrics import aggregate
from plantorv.evaluation.reference import FrameReference, ReferenceObject
from plantorv.evaluation.runconfig import RunConfig, RunSummary
from plantorv.evaluation.tables import (
    build_tables,
    table_one,
    table_three,
    table_two,
    to_csv,
    to_latex,
    to_markdown,
)
from plantorv.evaluation.tags import TagRules
from plantorv.model.scene import ImageSize


def _summary(seg: str, ann: str, source: str, method: str, depth_err: float, model: str | None = None) -> RunSummary:
    ref = FrameReference(frame_id=1, kind="aruco", image_size=ImageSize(width=10, height=10),
                         objects=(ReferenceObject(name="cup", ref_px=(0.0, 0.0), depth_mm=500.0),
                                  ReferenceObject(name="box", ref_px=(9.0, 9.0), depth_mm=600.0)))
    preds = [Prediction("a", "cup", (3.0, 4.0), 500.0 + depth_err)]
    rules = TagRules()
    metrics = aggregate([match_frame(1, preds, ref, rules, "paper")], [match_frame(1, preds, ref, rules, "one-to-one")])
    cfg = RunConfig(dataset="/d", segmenter=seg, annotator=ann, depth_source=source, depth_method=method,
                    options={"model": model} if model else {})
    return RunSummary(config=cfg, reference="aruco", frames_requested=(1,), frames_scored=(1,), metrics=metrics)


RUNS = [
    _summary("geometric", "heuristic", "sensor", "mask-median", 2.0),
    _summary("geometric", "heuristic", "sensor", "bbox-center", -8.0),
    _summary("geometric", "heuristic", "onnx-mono", "mask-median", 40.0),
    _summary("geometric", "heuristic", "onnx-mono", "bbox-center", 60.0),
    _summary("none", "vlm-only", "vlm", "vlm", 150.0, model="gpt-5.4"),
]


def test_evaluation_table_one_golden():
    t = table_one(RUNS)
    assert to_markdown(t).splitlines()[2:] == [
        "| Model | Recall [%] | Position median [px] | Position RMSE [px] | Depth median [mm] | Depth RMSE [mm] |",
        "|---|---|---|---|---|---|",
        "| gpt-5.4 | 50.0 | 5.0 | 5.0 | 150.0 | 150.0 |",
    ]
    tex = to_latex(t)
    assert r"{\sc Models} & {\sc Recall [\%]} & {\sc Median} & {\sc RMSE} & {\sc Median} & {\sc RMSE} \\" in tex
    assert r"\begin{tabular}{lccccc}" in tex


def test_evaluation_table_two_keeps_mask_median_and_names_other_depth_sources():
    t = table_two(RUNS)
    assert [r[:2] for r in t.rows] == [("geometric", "heuristic"), ("geometric", "heuristic [Mono]")]
    assert t.rows[0][2:] == ("50.0", "5.0", "5.0", "2.0", "2.0")
    assert to_csv(t).splitlines()[0] == (
        "Segmentation,Annotation,Recall [%],Position median [px],Position RMSE [px],Depth median [mm],Depth RMSE [mm]"
    )
    assert r"{\sc Segmentation} & {\sc Annotation} & {\sc Recall [\%]}" in to_latex(t)


def test_evaluation_table_three_layout_sensor_first():
    t = table_three(RUNS)
    assert t.columns[2:4] == ("RGB-D Mask median median [mm]", "RGB-D Mask median RMSE [mm]")
    assert t.columns[6:8] == ("Mono Mask median median [mm]", "Mono Mask median RMSE [mm]")
    assert t.rows == (("geometric", "heuristic", "2.0", "2.0", "8.0", "8.0", "40.0", "40.0", "60.0", "60.0"),)
    tex = to_latex(t)
    assert r"\cmidrule(lr){3-6} \cmidrule(lr){7-10}" in tex
    assert r"\begin{tabular}{llcccccccc}" in tex


def test_evaluation_build_tables_only_with_rows_and_escapes_latex():
    keys = [t.key for t in build_tables(RUNS[:1])]
    assert keys == ["table_II", "runs"]  # no baseline, no ablation
    odd = _summary("seg_1", "a&b", "sensor", "mask-median", 1.0)
    assert r"seg\_1" in to_latex(table_two([odd])) and r"a\&b" in to_latex(table_two([odd]))
