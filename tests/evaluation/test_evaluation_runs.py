"""The runner on its own: a perceiver built from the ground truth, failures, cache invalidation."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from plantorv.errors import PerceptionError
from plantorv.evaluation.evaluate import EvaluationRequest, evaluate
from plantorv.evaluation.runconfig import RunConfig
from plantorv.model.frame import RGBDFrame
from plantorv.model.scene import ImageSize, Scene, SceneObject


def _oracle(dataset: Path, fail_on: set[str] | None = None, calls: list[str] | None = None):
    """A perceiver that returns the ground-truth objects (bbox of the mask, exact top-face depth)."""

    def factory(config: RunConfig, rig: object):
        def build():
            def perceive(frame: RGBDFrame) -> Scene:
                n = frame.name.rsplit("_", 1)[-1]
                if calls is not None:
                    calls.append(n)
                if fail_on and n in fail_on:
                    if n == "2":
                        raise PerceptionError("segmenter found no support plane")
                    raise ValueError("a backend bug")
                gt = json.loads((dataset / "ground_truth" / f"gt_dataset_{n}.json").read_text())
                objs = [
                    SceneObject(id=o["id"], tag=o["name"], bbox=tuple(o["bbox"]), centroid_px=tuple(o["top_center_px"]),
                                depth_mm=o["top_depth_mm"], depth_method="ground-truth",
                                grasp_px=tuple(o["top_center_px"]), grasp_depth_mm=o["top_depth_mm"])
                    for o in gt["objects"] if o["visible_px"] > 0 and not o["held"]
                ]
                c = frame.rig.color
                return Scene(image_size=ImageSize(width=c.width, height=c.height), objects=tuple(objs))

            return perceive

        return build

    return factory


def _req(ds: Path, out: Path, **kw: object) -> EvaluationRequest:
    return EvaluationRequest(dataset=ds, out=out, segmenters=["geometric"], annotators=["heuristic"],
                             depth_sources=["sensor"], reference="ground-truth", **kw)  # type: ignore[arg-type]


def test_evaluation_oracle_perception_scores_perfectly(tiny_dataset, tmp_path):
    report = evaluate(_req(tiny_dataset, tmp_path / "res"), _oracle(tiny_dataset))
    m = report.results[0].summary.metrics
    assert m is not None and m.frames == 2
    assert m.recall == 1.0 and m.recall_1to1 == 1.0 and m.precision_1to1 == 1.0
    assert m.paper.depth_mm is not None and m.paper.depth_mm.max == pytest.approx(0.0, abs=1e-6)
    assert m.one_to_one.grasp_px is not None and m.one_to_one.grasp_px.max < 1e-6


def test_evaluation_failures_skip_frames_and_cache_follows_inputs(tiny_dataset, tmp_path):
    ds = tmp_path / "ds"
    shutil.copytree(tiny_dataset, ds)
    (ds / "rgb" / "rgb_dataset_3.png").write_bytes((ds / "rgb" / "rgb_dataset_1.png").read_bytes())
    calls: list[str] = []
    report = evaluate(_req(ds, tmp_path / "res", frames=[1, 2, 3]), _oracle(ds, {"2", "3"}, calls))
    s = report.results[0].summary
    assert s.frames_scored == (1,)
    reasons = {k.frame_id: k.reason for k in s.skipped}
    assert "no support plane" in reasons[2]
    assert reasons[3].startswith("reference: ground-truth file missing")  # frame 3 has no ground truth
    assert calls == ["1", "2"]  # frame 3 never reached the pipeline
    calls.clear()
    evaluate(_req(ds, tmp_path / "res", frames=[1]), _oracle(ds, set(), calls))
    assert calls == []  # cached
    (ds / "rgb" / "rgb_dataset_1.png").write_bytes((ds / "rgb" / "rgb_dataset_2.png").read_bytes())
    evaluate(_req(ds, tmp_path / "res", frames=[1]), _oracle(ds, set(), calls))
    assert calls == ["1"]  # the colour image changed, so the cached scene is stale


def test_evaluation_internal_error_on_one_frame_does_not_end_the_run(tiny_dataset, tmp_path):
    ds = tmp_path / "ds"
    shutil.copytree(tiny_dataset, ds)
    shutil.copy(ds / "ground_truth" / "gt_dataset_1.json", ds / "ground_truth" / "gt_dataset_3.json")
    for sub, name in (("rgb", "rgb_dataset_{}.png"), ("depth", "depth_dataset_{}.png")):
        shutil.copy(ds / sub / name.format(1), ds / sub / name.format(3))
    report = evaluate(_req(ds, tmp_path / "res", frames=[1, 3]), _oracle(ds, {"3"}))
    s = report.results[0].summary
    assert s.frames_scored == (1,)
    assert s.skipped[0].reason == "internal error: ValueError: a backend bug"
