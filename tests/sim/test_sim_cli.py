"""``plantorv sim render|demos|show``: the dataset layout it writes, and its one-line errors."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from plantorv.io.dataset import frame_indices, frame_paths
from plantorv.io.framefile import load_frame
from plantorv.io.rigfile import load_rig
from plantorv.sim.groundtruth import load_truth
from plantorv.sim.rig import default_rig
from plantorv.sim.scenes import load_world
from tests.conftest import assert_one_line_error


def test_render_random_scenes_writes_layout(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "ds"
    r = cli("sim", "render", "--scenes", "2", "--seed", "1", "--scale", "0.2", "--out", out)
    assert r.code == 0, r.err
    assert frame_indices(out) == [1, 2]
    rig = load_rig(out / "rig.yaml")
    assert rig.depth is not None and rig.T_base_camera is not None and rig.color.width == 384
    for k in (1, 2):
        p = frame_paths(out, k)
        frame = load_frame(p.rgb, p.depth, rig)  # sizes and dtypes fit the rig
        assert frame.depth.dtype == np.uint16 and frame.depth.shape == (rig.depth.height, rig.depth.width)
        assert p.rgb_aruco.is_file()
        gt = load_truth(p.ground_truth.read_text())
        assert gt.frame == k and gt.source == f"sim:random:1:{k}"
        assert load_world(gt.source).to_dict() == gt.world  # the source string rebuilds the world
    aruco = yaml.safe_load((out / "aruco.yaml").read_text())
    assert aruco["dictionary"] == "DICT_6X6_250" and aruco["world_marker_id"] == 1 and aruco["base_marker_id"] == 2
    assert set(aruco["frames"]) == {1, 2} and min(aruco["frames"][1]["markers"]) == 4
    labels = (out / "labels.txt").read_text().splitlines()
    assert labels and all(" " in lab for lab in labels)
    assert not [f for f in out.rglob(".*")]  # no temporary files left behind
    # Same seed, same dataset.
    again = tmp_path / "again"
    assert cli("sim", "render", "--scenes", "2", "--seed", "1", "--scale", "0.2", "--out", again).code == 0
    assert (again / "depth" / "depth_dataset_2.png").read_bytes() == (out / "depth" / "depth_dataset_2.png").read_bytes()


def test_render_demo_no_noise(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    r = cli("sim", "render", "--demo", "tower", "--no-noise", "--scale", "0.2", "--out", tmp_path)
    assert r.code == 0, r.err
    gt = load_truth(frame_paths(tmp_path, 1).ground_truth.read_text())
    assert gt.source == "sim:demo:tower" and list(gt.labels) == ["Red tray", "Blue tray", "Yellow block", "Orange block", "Red block"]
    assert not gt.settings.depth_effects.noise and gt.settings.color_noise == 0
    assert (tmp_path / "labels.txt").read_text().splitlines() == list(gt.labels)


def test_demos_and_show(cli) -> None:  # type: ignore[no-untyped-def]
    r = cli("sim", "demos")
    assert r.code == 0
    for name in ("trays (default)", "sort-trays", "tower", "colors", "Black power adapter"):
        assert name in r.out
    r = cli("sim", "show")
    assert r.code == 0 and "blue_block_2" in r.out and "in red_tray" in r.out
    r = cli("sim", "show", "--seed", "4", "--index", "2")
    assert r.code == 0 and "sim:random:4:2" in r.out


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (("--demo", "castle"), ("unknown demo scene 'castle'", "trays, sort-trays, tower, colors")),
        (("--scenes", "0"), ("--scenes", "at least 1")),
        (("--scenes", "2", "--demo", "tower"), ("only one of --scenes",)),
        (("--world", "/nonexistent/w.json"), ("/nonexistent/w.json", "cannot read world file")),
        (("--scale", "0"), ("--scale",)),
        (("--marker-side", "0.5"), ("--marker-side",)),
    ],
)
def test_render_bad_input(cli, tmp_path: Path, args: tuple[str, ...], needles: tuple[str, ...]) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "ds"
    assert_one_line_error(cli("sim", "render", "--out", out, *args), *needles)
    assert not out.exists()  # nothing written


def test_render_unwritable_out(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    assert_one_line_error(cli("sim", "render", "--scale", "0.2", "--out", afile), str(afile), "not a folder")
    if os.geteuid() != 0:  # root ignores permissions
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            assert_one_line_error(cli("sim", "render", "--scale", "0.2", "--out", ro / "sub"), "cannot write")
        finally:
            ro.chmod(0o700)


def test_show_bad_input(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    assert_one_line_error(cli("sim", "show", "--demo", "nope"), "unknown demo scene")
    bad = tmp_path / "w.json"
    bad.write_text("[]")
    assert_one_line_error(cli("sim", "show", "--world", bad), str(bad), "not a world")
    assert_one_line_error(cli("sim", "show", "--demo", "tower", "--seed", "1"), "one of")


def test_sim_femto_preset_matches_default_rig() -> None:
    a, b = load_rig("sim-femto"), default_rig()
    assert a.color == b.color and a.depth == b.depth
    assert np.allclose(a.extrinsic.matrix(), b.extrinsic.matrix()) and a.T_base_camera is not None and b.T_base_camera is not None
    assert np.allclose(a.T_base_camera.matrix(), b.T_base_camera.matrix())


def test_frame_source_and_frame_helpers(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from plantorv.sim.dataset import frame_source
    from plantorv.sim.render import RenderSettings, render
    from plantorv.sim.scenes import demo_world

    assert cli("sim", "render", "--demo", "colors", "--scale", "0.2", "--out", tmp_path).code == 0
    assert frame_source(tmp_path, 1) == "sim:demo:colors"
    assert frame_source(tmp_path, 2) is None
    rig = default_rig(0.2)
    frame = render(demo_world("colors"), rig, RenderSettings(aruco=False)).frame(rig, "colors")
    assert frame.rgb.shape == (rig.color.height, rig.color.width, 3) and frame.name == "colors"


def test_render_saved_world_after_a_move(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from plantorv.sim.scenes import demo_world

    w = demo_world("trays")
    w.move("red_block", 0.265, 0.204, 0.14)  # into the red tray, beside the blue block
    saved = w.save(tmp_path / "after.json")
    out = tmp_path / "ds"
    assert cli("sim", "render", "--world", saved, "--scale", "0.2", "--out", out).code == 0
    gt = load_truth(frame_paths(out, 1).ground_truth.read_text())
    assert gt.object("red_block").support == "red_tray" and gt.object("red_block").visible_px > 0
    assert gt.source.startswith("sim:file:") and load_world(gt.source).to_dict() == w.to_dict()
