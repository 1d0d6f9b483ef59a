"""``plantorv evaluate`` end to end on a tiny rendered dataset (real sim, real perception, real ArUco)."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from tests.conftest import assert_one_line_error
from tests.netserver import FakeServer, openai_chat


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_evaluation_cli_writes_tables_and_checks_aruco_against_ground_truth(cli, tiny_dataset, tmp_path):
    out = tmp_path / "res"
    r = cli("evaluate", tiny_dataset, "--out", out, "--ablation", "depth-method")
    assert r.code == 0, r.err
    assert "**Table II: pipeline configurations**" in r.out
    assert "**Table III: depth-method ablation**" in r.out
    assert "| geometric | heuristic |" in r.out
    assert "ArUco vs ground truth over" in r.out
    for key in ("table_II", "table_III", "runs"):
        for ext in ("csv", "md", "tex"):
            assert (out / "tables" / f"{key}.{ext}").is_file()
    assert not (out / "tables" / "table_I.csv").exists()  # no baseline run was asked for
    tex = (out / "tables" / "table_III.tex").read_text()
    assert r"\multicolumn{4}{c}{{\sc RGB-D}}" in tex and r"{\sc Mask median}" in tex
    refs = sorted(p.name for p in (out / "references" / "aruco").glob("ref_*.json"))
    assert refs == ["ref_1.json", "ref_2.json"]
    rows = list(csv.DictReader((out / "references" / "aruco_vs_ground_truth.csv").open()))
    assert rows, "ArUco references should pair with ground-truth objects"
    centre = sorted(float(x["center_error_px"]) for x in rows)
    assert centre[len(centre) // 2] < 0.5  # the renderer's marker centre, to sub-pixel
    summary = json.loads((out / "runs" / "geometric_heuristic_sensor_mask-median" / "aruco" / "summary.json").read_text())
    assert summary["frames_scored"] == [1, 2]
    assert 0.0 < summary["metrics"]["recall"] <= 1.0
    objects = list(csv.DictReader((out / "runs" / "geometric_heuristic_sensor_mask-median" / "aruco" / "objects.csv").open()))
    assert {"paper", "one-to-one"} == {o["mode"] for o in objects}


def test_evaluation_cli_ground_truth_reference_and_cache_reuse(cli, tiny_dataset, tmp_path):
    out = tmp_path / "res"
    first = cli("evaluate", tiny_dataset, "--out", out, "--reference", "ground-truth", "--frames", "1-2")
    assert first.code == 0, first.err
    scene = out / "runs" / "geometric_heuristic_sensor_mask-median" / "scenes" / "scene_1.json"
    stamp = scene.stat().st_mtime_ns
    again = cli("evaluate", tiny_dataset, "--out", out, "--reference", "ground-truth", "--frames", "1-2")
    assert again.code == 0
    assert scene.stat().st_mtime_ns == stamp  # served from the cache
    assert again.out.split("tables written")[0].count("Table II") == 1


def test_evaluation_cli_bad_frames_are_skipped_with_reasons(cli, tiny_dataset, tmp_path):
    ds = _copy(tiny_dataset, tmp_path / "ds")
    (ds / "depth" / "depth_dataset_2.png").unlink()
    out = tmp_path / "res"
    r = cli("evaluate", ds, "--out", out)
    assert r.code == 0, r.err  # frame 1 still scores
    assert "1 scored, 1 skipped" in r.out
    assert "frame 2: depth image missing" in r.out
    skipped = list(csv.DictReader((out / "skipped.csv").open()))
    assert [(s["frame"], "depth image missing" in s["reason"]) for s in skipped] == [("2", True)]


def test_evaluation_cli_no_scorable_frame_exits_2(cli, tiny_dataset, tmp_path):
    ds = _copy(tiny_dataset, tmp_path / "ds")
    shutil.rmtree(ds / "rgb_aruco")
    r = cli("evaluate", ds, "--out", tmp_path / "res")
    assert_one_line_error(r, "no frame could be scored", "marker image missing")


def test_evaluation_cli_other_configuration_is_reported_not_mixed(cli, tiny_dataset, tmp_path):
    out = tmp_path / "res"
    assert cli("evaluate", tiny_dataset, "--out", out, "--frames", "1", "--reference", "ground-truth").code == 0
    cfg = out / "runs" / "geometric_heuristic_sensor_mask-median" / "config.json"
    data = json.loads(cfg.read_text())
    data["labels"] = ["something else"]
    cfg.write_text(json.dumps(data))
    r = cli("evaluate", tiny_dataset, "--out", out, "--frames", "1", "--reference", "ground-truth")
    assert_one_line_error(r, "no frame could be scored", "another configuration", "labels", "--overwrite")
    ok = cli("evaluate", tiny_dataset, "--out", out, "--frames", "1", "--reference", "ground-truth", "--overwrite")
    assert ok.code == 0, ok.err


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--reference", "lidar"], ["unknown reference 'lidar'"]),
        (["--segmenter", "nope"], ["unknown segmenter backend 'nope'", "geometric"]),
        (["--depth-method", "mean"], ["unknown depth method 'mean'"]),
        (["--frames", "5-2"], ["--frames", "end before start"]),
        (["--ablation", "lens"], ["unknown ablation 'lens'"]),
    ],
)
def test_evaluation_cli_bad_options_are_one_line_errors(cli, tiny_dataset, tmp_path, args, needles):
    r = cli("evaluate", tiny_dataset, "--out", tmp_path / "res", *args)
    assert_one_line_error(r, *needles)


def test_evaluation_cli_missing_dataset_and_rig(cli, tmp_path):
    assert_one_line_error(cli("evaluate", tmp_path / "nowhere", "--out", tmp_path / "res"), "dataset folder not found")
    (tmp_path / "ds" / "rgb").mkdir(parents=True)
    (tmp_path / "ds" / "rgb" / "rgb_dataset_1.png").write_bytes(b"")
    assert_one_line_error(cli("evaluate", tmp_path / "ds", "--out", tmp_path / "res"), "rig.yaml", "--rig")


def test_evaluation_cli_vlm_only_baseline_fills_table_one(cli, tiny_dataset, tmp_path, monkeypatch):
    monkeypatch.setenv("PLANTORV_CACHE_DIR", str(tmp_path / "vlm-cache"))
    gt = json.loads((tiny_dataset / "ground_truth" / "gt_dataset_1.json").read_text())
    seen = [o for o in gt["objects"] if o["visible_px"] > 0 and not o["held"]]
    answer = {"objects": [{"tag": o["name"], "description": "", "bbox": o["bbox"], "depth_mm": o["top_depth_mm"] + 50.0}
                          for o in seen]}
    with FakeServer(lambda _req: openai_chat(json.dumps(answer))) as srv:
        r = cli("evaluate", tiny_dataset, "--out", tmp_path / "res", "--frames", "1", "--reference", "ground-truth",
                "--baseline", "vlm-only", "--endpoint", f"{srv.url}/v1", "--model", "fake-vlm", "--api-key-env", "none")
    assert r.code == 0, r.err
    assert [q.path for q in srv.requests] == ["/v1/chat/completions"]  # one call for the frame
    assert "**Table I: VLM-only baseline**" in r.out
    row = next(ln for ln in r.out.splitlines() if ln.startswith("| fake-vlm |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "100.0"  # every tag named
    assert float(cells[4]) == pytest.approx(50.0, abs=0.5)  # the +50 mm the fake model adds
    assert (tmp_path / "res" / "tables" / "table_I.tex").is_file()


def test_evaluation_cli_unknown_marker_id_is_a_reference_note(cli, tiny_dataset, tmp_path):
    import yaml

    ds = _copy(tiny_dataset, tmp_path / "ds")
    doc = yaml.safe_load((ds / "aruco.yaml").read_text())
    markers = doc["frames"][1]["markers"]
    dropped = sorted(markers)[0]
    del markers[dropped]
    (ds / "aruco.yaml").write_text(yaml.safe_dump(doc))
    r = cli("evaluate", ds, "--out", tmp_path / "res", "--frames", "1")
    assert r.code == 0, r.err
    assert f"reference note, frame 1: marker id {dropped} is not in the marker map" in r.out
