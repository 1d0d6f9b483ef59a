"""Instance scores against hand-labelled frames, the labelled-frames folder, and its benchmark."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.errors import EvaluationError, InputError
from plantorv.evaluation.instances import label_masks, score_instances, totals
from plantorv.evaluation.labelled import index_entries, load_labelled


def _labels() -> np.ndarray:
    lab = np.zeros((40, 60), np.int32)
    lab[5:15, 5:15] = 1
    lab[5:15, 30:45] = 2
    lab[25:35, 10:50] = 3
    return lab


def test_scores_count_matches_splits_inventions_and_counts() -> None:
    truth = label_masks(_labels())
    a = truth[0].copy()
    thirds = []  # object 2 cut into three pieces (print cutting a box): none of them is it
    for lo, hi in ((30, 35), (35, 40), (40, 45)):
        piece = truth[1].copy()
        piece[:, :lo] = False
        piece[:, hi:] = False
        thirds.append(piece)
    floor = np.zeros_like(a)
    floor[0:4, 50:60] = True  # off every object
    s = score_instances([a, *thirds, floor], truth)
    assert (s.n_truth, s.n_pred, s.matched, s.invented) == (3, 5, 1, 1)
    assert s.recall == pytest.approx(1 / 3) and s.precision == pytest.approx(1 / 5)
    assert s.ratio == pytest.approx(5 / 3) and not s.exact_count
    exact = score_instances(truth, truth)
    assert exact.recall == exact.precision == 1.0 and exact.exact_count and exact.invented == 0
    count_only = score_instances([a, floor], None, n_truth=2)
    assert count_only.recall is None and count_only.exact_count
    t = totals([s, exact, count_only])
    assert t.frames == 3 and t.exact_frames == 2
    assert t.recall == pytest.approx(4 / 6) and t.precision == pytest.approx(4 / 8)
    assert t.invented_per_frame == pytest.approx(0.5)
    with pytest.raises(ValueError, match="n_truth"):
        score_instances([a], None)


def _folder(tmp: Path, *, count_only: bool = False) -> Path:
    d = tmp / "f1"
    d.mkdir()
    lab = _labels()
    rgb = np.full((40, 60, 3), 120, np.uint8)
    depth = np.full((40, 60), 800, np.uint16)
    cv2.imwrite(str(d / "rgb.png"), rgb)
    cv2.imwrite(str(d / "depth.png"), depth)
    cv2.imwrite(str(d / "labels.png"), lab.astype(np.uint16))
    (d / "rig.yaml").write_text("color:\n  width: 60\n  height: 40\n  fx: 50.0\n  fy: 50.0\n  cx: 29.5\n  cy: 19.5\n",
                                encoding="utf-8")
    entry = {"set": "t", "frame": "1", "count": 3, "count_only": count_only, "rgb": "f1/rgb.png",
             "depth": "f1/depth.png", "labels": "f1/labels.png", "rig": "f1/rig.yaml", "objects": [{"name": "a"}]}
    (tmp / "index.json").write_text(json.dumps([entry]), encoding="utf-8")
    return tmp


def test_the_labelled_folder_loads_frames_and_labels(tmp_path: Path) -> None:
    root = _folder(tmp_path)
    (e,) = index_entries(root)
    lf = load_labelled(root, e)
    assert lf.name == "t_1" and lf.count == 3 and lf.truth is not None
    assert len(label_masks(lf.truth)) == 3 and lf.frame.rgb.shape == (40, 60, 3)


def test_a_count_only_frame_has_no_labels(tmp_path: Path) -> None:
    root = _folder(tmp_path, count_only=True)
    lf = load_labelled(root, index_entries(root)[0])
    assert lf.truth is None and lf.count == 3


def test_a_broken_folder_says_what_is_wrong(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="index.json"):
        index_entries(tmp_path)
    (tmp_path / "index.json").write_text('{"not": "a list"}', encoding="utf-8")
    with pytest.raises(EvaluationError, match="list"):
        index_entries(tmp_path)
    (tmp_path / "x").mkdir()
    root = _folder(tmp_path / "x")
    entry = index_entries(root)[0]
    with pytest.raises(EvaluationError, match="'labels' path"):
        load_labelled(root, {k: v for k, v in entry.items() if k != "labels"})
    cv2.imwrite(str(root / "f1" / "labels.png"), np.zeros((10, 10), np.uint16))
    with pytest.raises(EvaluationError, match="labels image is 10x10"):
        load_labelled(root, entry)


def test_the_real_frames_benchmark_scores_a_folder_and_skips_without_one(tmp_path: Path) -> None:
    from bench.bench_realframes import run

    rows = run(quick=True, root=tmp_path / "nowhere")
    assert len(rows) == 1 and "skipped" in rows[0].note
    root = _folder(tmp_path)
    rows = run(quick=True, root=root)
    assert rows[-1].case == "total" and "1 frames" in rows[-1].note and "objects 0/3" in rows[0].note
