"""``plantorv perceive``: files, dataset layout, bad inputs (one-line errors, nothing written)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from plantorv.io.images import write_depth, write_rgb
from tests.conftest import assert_one_line_error
from tests.perception.perception_core_synth import demo_objects, frame_of, small_rig


def _rig_yaml(path: Path) -> Path:
    rig = small_rig(480, 270)
    c = rig.color
    t = rig.T_base_camera
    assert t is not None
    doc = {
        "name": "test",
        "color": {"width": c.width, "height": c.height, "fx": c.fx, "fy": c.fy, "cx": c.cx, "cy": c.cy},
        "T_base_camera": {"rotation": [list(r) for r in t.rotation], "translation_m": list(t.translation_m)},
    }
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("perceive")
    frame, _ = frame_of(demo_objects(), small_rig(480, 270))
    out = {"rgb": d / "rgb.png", "depth": d / "depth.png", "rig": _rig_yaml(d / "rig.yaml"), "dir": d}
    write_rgb(out["rgb"], frame.rgb)
    write_depth(out["depth"], frame.depth)
    (d / "labels.txt").write_text("# tags\nBlue tray\nRed tray\nGreen block\nYellow block\nPurple block\n"
                                  "Orange cylinder\nWhite block\n", encoding="utf-8")
    zero = d / "zero.png"
    write_depth(zero, np.zeros_like(frame.depth))
    out["zero"] = zero
    small = d / "small.png"
    write_depth(small, frame.depth[:100, :100].copy())
    out["small"] = small
    (d / "empty.txt").write_text("\n# nothing\n\n", encoding="utf-8")
    return out


def test_perceive_files_writes_scene_and_overlay(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "s.json"
    r = cli("perceive", "--rgb", files["rgb"], "--depth", files["depth"], "--rig", files["rig"],
            "--labels", files["dir"] / "labels.txt", "-o", out, "--overlay", tmp_path / "o.png")
    assert r.code == 0, r.err
    data = json.loads(out.read_text())
    tags = {o["tag"] for o in data["objects"]}
    assert {"Blue tray", "Green block", "Yellow block", "Purple block", "White block"} <= tags
    assert data["provenance"]["segmenter"] == "geometric" and data["provenance"]["annotator"] == "heuristic"
    assert all(o["grasp_px"] is not None and o["position_base_m"] is not None for o in data["objects"])
    assert (tmp_path / "o.png").stat().st_size > 1000
    assert "objects (480x270)" in r.out


def test_perceive_dataset_layout(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    root = tmp_path / "ds"
    (root / "rgb").mkdir(parents=True)
    (root / "depth").mkdir()
    (root / "rgb" / "rgb_dataset_3.png").write_bytes(files["rgb"].read_bytes())
    (root / "depth" / "depth_dataset_3.png").write_bytes(files["depth"].read_bytes())
    (root / "rig.yaml").write_bytes(files["rig"].read_bytes())
    (root / "labels.txt").write_text("Blue tray\nWhite block\n", encoding="utf-8")
    out = tmp_path / "scene.json"
    r = cli("perceive", "--scene-dir", root, "--frame", "3", "-o", out)
    assert r.code == 0, r.err
    data = json.loads(out.read_text())
    assert data["provenance"]["labels"] == ["Blue tray", "White block"]
    assert (tmp_path / "scene_overlay.png").is_file()


@pytest.mark.parametrize(
    ("case", "needles"),
    [
        ("zero", ("no valid depth", "zero.png")),
        ("small", ("depth",)),
        ("empty_labels", ("label file is empty", "empty.txt")),
        ("missing_rgb", ("not found", "nope.png")),
        ("bad_segmenter", ("unknown segmenter backend 'magic'", "geometric")),
        ("bad_annotator", ("unknown annotator backend 'oracle'",)),
        ("bad_depth_source", ("unknown depth backend 'lidar'",)),
        ("partial", ("--rgb, --depth and --rig together",)),
        ("bad_method", ("unknown depth method",)),
    ],
)
def test_bad_inputs_are_one_line_errors_and_write_nothing(cli, files, tmp_path: Path, case: str,  # type: ignore[no-untyped-def]
                                                          needles: tuple[str, ...]) -> None:
    out = tmp_path / "scene.json"
    base = ["perceive", "--rgb", files["rgb"], "--depth", files["depth"], "--rig", files["rig"], "-o", out]
    args = {
        "zero": ["perceive", "--rgb", files["rgb"], "--depth", files["zero"], "--rig", files["rig"], "-o", out],
        "small": ["perceive", "--rgb", files["rgb"], "--depth", files["small"], "--rig", files["rig"], "-o", out],
        "empty_labels": [*base, "--labels", files["dir"] / "empty.txt"],
        "missing_rgb": ["perceive", "--rgb", tmp_path / "nope.png", "--depth", files["depth"], "--rig", files["rig"],
                        "-o", out],
        "bad_segmenter": [*base, "--segmenter", "magic"],
        "bad_annotator": [*base, "--annotator", "oracle"],
        "bad_depth_source": [*base, "--depth-source", "lidar"],
        "partial": ["perceive", "--rgb", files["rgb"], "-o", out],
        "bad_method": [*base, "--depth-method", "guess"],
    }[case]
    r = cli(*args)
    assert_one_line_error(r, *needles)
    assert not out.exists() and not (tmp_path / "scene_overlay.png").exists()
    assert list(tmp_path.iterdir()) == []


def test_all_nan_float_depth_is_refused(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    nan = tmp_path / "nan.npy"
    np.save(nan, np.full((270, 480), np.nan, np.float32))
    out = tmp_path / "scene.json"
    r = cli("perceive", "--rgb", files["rgb"], "--depth", nan, "--rig", files["rig"], "-o", out)
    assert_one_line_error(r, "no valid depth", "nan.npy")
    assert not out.exists()


def test_no_input_perceives_the_default_synthetic_scene(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "scene.json"
    r = cli("perceive", "-o", out)
    assert r.code == 0, r.err
    data = json.loads(out.read_text())
    assert data["provenance"]["source"] == "sim:demo:trays"
    tags = [o["tag"] for o in data["objects"]]
    for name in ("Red tray", "Blue tray", "Green tray", "Red block", "Green block"):
        assert name in tags
    assert tags.count("Blue block") == 2  # one on the table, one inside the red tray
    assert (tmp_path / "scene_overlay.png").is_file()


def test_demo_takes_any_simulator_source(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """``--demo`` reads every sim: source the other commands read (a random world here), and names the one
    it rendered in the scene's provenance; a bad one is a one-line error."""
    from plantorv.sim.scenes import random_world

    out = tmp_path / "scene.json"
    r = cli("perceive", "--demo", "sim:random:40031:1", "-o", out)
    assert r.code == 0, r.err
    data = json.loads(out.read_text())
    assert data["provenance"]["source"] == "sim:random:40031:1"
    want = {o.color for o in random_world(40031, 1).placed if o.kind == "tray"}
    seen = {o["tag"].split()[0].lower() for o in data["objects"] if o["tag"].lower().endswith("tray")}
    assert want <= seen, (want, seen)
    assert_one_line_error(cli("perceive", "--demo", "sim:random:x", "-o", tmp_path / "b.json"), "sim:random:x")
