"""Ground-truth references, marker maps per frame, and the reference cache."""

from __future__ import annotations

import json

import numpy as np
import pytest

from plantorv.errors import ConfigError, ReferenceFileError
from plantorv.evaluation.groundtruth import load_ground_truth, reference_from_ground_truth
from plantorv.evaluation.markers import marker_config_for_dataset, parse_marker_config
from plantorv.evaluation.referencing import agreement, build_references
from plantorv.io.images import write_rgb
from tests.evaluation.conftest import PlacedMarker, facing_camera, render_markers


def _gt(*objects: dict) -> dict:
    return {"objects": list(objects), "rig": {"color": {"width": 640, "height": 480}}}


def test_evaluation_ground_truth_keeps_visible_objects_only():
    data = _gt(
        {"name": "red block", "top_center_px": [10.0, 20.0], "top_depth_mm": 700.0, "visible_px": 50, "marker_id": 4},
        {"name": "held cup", "top_center_px": None, "top_depth_mm": None, "visible_px": 0, "held": True},
        {"name": "hidden", "top_center_px": [1.0, 1.0], "top_depth_mm": 800.0, "visible_px": 0},
    )
    ref = reference_from_ground_truth(data, frame_id=5)
    assert ref.kind == "ground-truth" and ref.frame_id == 5
    assert (ref.image_size.width, ref.image_size.height) == (640, 480)
    assert [(o.name, o.ref_px, o.depth_mm, o.marker_id) for o in ref.objects] == [("red block", (10.0, 20.0), 700.0, 4)]


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        ("{not json", "not valid JSON"),
        ('{"things": []}', "'objects' list"),
        ('{"objects": [{"name": "x"}]}', "top-face centre pixel is missing"),
        ('{"objects": [{"top_center_px": [1, 2]}]}', "tag is missing"),
    ],
)
def test_evaluation_bad_ground_truth_files_name_the_problem(tmp_path, content, needle):
    p = tmp_path / "gt_dataset_1.json"
    p.write_text(content)
    with pytest.raises(ReferenceFileError, match=needle):
        load_ground_truth(p, 1)
    with pytest.raises(ReferenceFileError, match="not found"):
        load_ground_truth(tmp_path / "missing.json", 1)


def test_evaluation_marker_map_per_frame_ids_and_sides():
    text = """
dictionary: DICT_6X6_250
marker_side_m: 0.03
sticker: informational text is ignored
world_marker_id: 1
base_marker_id: 2
T_base_world_marker: {rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], translation_m: [0, 0, 0]}
frames:
  1: {source: sim, markers: {4: {object_id: obj1, name: red block, side_m: 0.02}}}
  2: {markers: {4: {object_id: obj1, name: blue cup, side_m: 0.03}}}
"""
    cfg = parse_marker_config(text, source="aruco.yaml")
    assert cfg.for_frame(1).name_of(4) == "red block" and cfg.for_frame(1).side_of(4) == 0.02
    assert cfg.for_frame(2).name_of(4) == "blue cup"
    assert cfg.for_frame(3).name_of(4) is None and cfg.side_of(1) == 0.03
    assert cfg.name_of(2) is None  # the base is not an object unless base_is_object
    with pytest.raises(ConfigError, match="frames"):
        parse_marker_config("frames: {one: {markers: {4: {name: x}}}}\n")


def test_evaluation_references_are_cached_by_input_digest(tmp_path, camera):
    ds = tmp_path / "ds"
    (ds / "rgb_aruco").mkdir(parents=True)
    (ds / "aruco.yaml").write_text("objects: {4: cube}\nmarker_side_m: 0.095\n")
    ms = [PlacedMarker(1, facing_camera(), np.array([0.0, 0.1, 0.8])), PlacedMarker(4, facing_camera(), np.array([0.1, -0.05, 0.6]))]
    image = ds / "rgb_aruco" / "rgb_dataset_aruco_1.png"
    write_rgb(image, render_markers(camera, ms))
    cfg = marker_config_for_dataset(ds)
    out = tmp_path / "res"
    first = build_references(ds, [1, 2], "aruco", camera=camera, markers=cfg, out=out)
    assert isinstance(first[2], str) and "marker image missing" in first[2]
    saved = out / "references" / "aruco" / "ref_1.json"
    stamp = saved.stat().st_mtime_ns
    again = build_references(ds, [1], "aruco", camera=camera, markers=cfg, out=out)
    assert again[1] == first[1] and saved.stat().st_mtime_ns == stamp
    ms[1] = PlacedMarker(4, facing_camera(), np.array([0.1, -0.05, 0.7]))
    write_rgb(image, render_markers(camera, ms))
    moved = build_references(ds, [1], "aruco", camera=camera, markers=cfg, out=out)[1]
    assert not isinstance(moved, str) and moved.objects[0].depth_mm == pytest.approx(700.0, rel=0.01)
    # agreement pairs the ArUco reference with a ground truth of the same marker id
    (ds / "ground_truth").mkdir()
    centre = camera.project(ms[1].t[None])[0]
    (ds / "ground_truth" / "gt_dataset_1.json").write_text(json.dumps(_gt(
        {"name": "cube", "marker_id": 4, "top_center_px": centre.tolist(), "top_depth_mm": 700.0, "visible_px": 10})))
    truth = build_references(ds, [1], "ground-truth", camera=camera, markers=cfg)
    a = agreement({1: moved}, truth)
    assert len(a.rows) == 1 and a.detected == 1.0
    assert a.center_px is not None and a.center_px.max < 0.3
    assert a.depth_mm is not None and a.depth_mm.max < 3.0
