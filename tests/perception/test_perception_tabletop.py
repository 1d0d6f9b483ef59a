"""Real tabletops (issue 13): only what stands on the table is an object, print never splits one, stacks
stay apart, and frames with no table are refused — on small frames of :mod:`perception_tabletop_synth`
(a finite table, the floor, a wall, furniture, a lamp, printed packaging, a stereo-like sensor)."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.errors import PerceptionError
from plantorv.evaluation.instances import label_masks, score_instances
from plantorv.perception.pipeline import perceive
from plantorv.perception.registration import deproject_image
from plantorv.perception.table import fit_table
from tests.conftest import CliResult, assert_one_line_error
from tests.perception.perception_tabletop_synth import Box, printed, render, rig_vga, table

RED, BLUE, YELLOW, WHITE = (0.8, 0.1, 0.1), (0.1, 0.3, 0.8), (0.9, 0.8, 0.1), (0.9, 0.9, 0.9)


def _scenery() -> list[Box]:
    return [
        Box((1.2, 0.0, -0.75), (0.3, 0.3, 0.6), (0.6, 0.3, 0.2)),  # a chair on the floor beyond the table
        Box((0.80, 0.0, 0.0), (0.02, 2.0, 1.0), (0.85, 0.85, 0.8)),  # a wall at the table's far edge
        Box((0.35, 0.0, 0.40), (0.10, 0.10, 0.05), WHITE),  # a lamp over the table
    ]


def _objects() -> list[Box]:
    return [
        Box((0.35, -0.22, 0.0), (0.06, 0.06, 0.06), RED, instance=1),
        Box((0.40, 0.0, 0.0), (0.06, 0.14, 0.20), RED, instance=2, texture=printed(1, RED)),
        Box((0.30, 0.22, 0.0), (0.05, 0.05, 0.05), BLUE, instance=3),
        Box((0.30, 0.22, 0.05), (0.04, 0.04, 0.04), YELLOW, instance=4, yaw=0.3),
    ]


def _score(boxes: list[Box], **sensor: float) -> tuple[object, object]:
    frame, inst = render(boxes, rig_vga(), **sensor)  # type: ignore[arg-type]
    scene = perceive(frame)
    return scene, score_instances([o.mask.decode() for o in scene.objects], label_masks(inst))


@pytest.mark.parametrize(("smear_px", "noise_mm"), [(0, 0.0), (2, 2.0)])
def test_only_what_stands_on_the_table_is_an_object(smear_px: int, noise_mm: float) -> None:
    # Before: the floor, the chair, the wall and the lamp were objects too, and the printed box was cut
    # into pieces of colour.
    _, s = _score(table() + _objects() + _scenery(), smear_px=smear_px, noise_mm=noise_mm)
    assert s.n_truth == 4  # type: ignore[attr-defined]
    assert (s.matched, s.n_pred, s.invented) == (4, 4, 0), s  # type: ignore[attr-defined]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_print_never_splits_an_object(seed: int) -> None:
    box = Box((0.38, 0.0, 0.0), (0.07, 0.16, 0.22), YELLOW, instance=1, texture=printed(seed, YELLOW, 0.01))
    scene, s = _score(table() + [box], noise_mm=1.5)
    assert s.n_pred == 1 and s.matched == 1, (s, [o.tag for o in scene.objects])  # type: ignore[attr-defined]
    assert min(s.ious) > 0.8  # type: ignore[attr-defined]


def test_two_uniform_blocks_stacked_stay_two() -> None:
    # Same size, same yaw: no top face of the lower block shows, only colour tells them apart.
    boxes = table() + [Box((0.35, 0.0, 0.0), (0.05, 0.05, 0.05), BLUE, instance=1),
                       Box((0.35, 0.0, 0.05), (0.05, 0.05, 0.05), YELLOW, instance=2)]
    _, s = _score(boxes, smear_px=1, noise_mm=1.0)
    assert (s.matched, s.n_pred) == (2, 2), s  # type: ignore[attr-defined]


def test_a_lamp_over_an_empty_table_is_no_object() -> None:
    _, s = _score(table() + [Box((0.35, 0.05, 0.30), (0.12, 0.12, 0.06), WHITE)])
    assert s.n_pred == 0, s  # type: ignore[attr-defined]


def _points(boxes: list[Box], **rig: float) -> tuple[np.ndarray, object]:
    frame, _ = render(boxes, rig_vga(**rig))  # type: ignore[arg-type]
    d = frame.depth.astype(np.float32) / 1000.0
    d[d <= 0] = np.nan
    return deproject_image(d, frame.rig.color), frame.rig


def test_with_the_robot_base_known_the_table_is_the_horizontal_plane() -> None:
    # A wall the camera looks straight at fills most of the view; the table is a strip below it.
    boxes = [Box((0.35, 0.0, -0.03), (0.5, 1.2, 0.03), (0.55, 0.40, 0.28)),
             Box((0.45, 0.0, 0.0), (0.02, 3.0, 2.0), (0.7, 0.7, 0.7))]
    pts, rig = _points(boxes, elevation_deg=15.0, distance_m=0.6)
    t = fit_table(pts, rig.T_base_camera)  # type: ignore[attr-defined]
    up = np.asarray(rig.T_base_camera.rotation)[2]  # type: ignore[attr-defined]
    assert abs(float(np.asarray(t.plane.normal) @ up)) > math.cos(math.radians(3.0))
    free = fit_table(pts, None)  # without the base the biggest plane facing the camera wins: the wall
    assert abs(float(np.asarray(free.plane.normal) @ up)) < 0.5


def test_the_table_is_not_the_floor_behind_it() -> None:
    # A small table, a lot of floor beyond it (and below it, out of the working range).
    boxes = [Box((0.35, 0.0, -0.03), (0.35, 0.45, 0.03), (0.55, 0.40, 0.28)),
             Box((2.0, 0.0, -0.80), (6.0, 8.0, 0.05), (0.35, 0.36, 0.38))]
    pts, rig = _points(boxes, elevation_deg=25.0, distance_m=0.7)
    t = fit_table(pts, None)
    table_pts = pts[np.isfinite(pts[..., 2]) & (pts[..., 2] < 1.0)]
    assert float(np.median(np.abs(table_pts @ np.asarray(t.plane.normal, np.float32) + np.float32(t.plane.d)))) < 0.003


def _write(tmp: Path, rgb: np.ndarray, depth: np.ndarray) -> tuple[Path, Path, Path]:
    rgb_p, depth_p, rig_p = tmp / "rgb.png", tmp / "depth.png", tmp / "rig.yaml"
    cv2.imwrite(str(rgb_p), rgb[..., ::-1])
    cv2.imwrite(str(depth_p), depth)
    rig_p.write_text("color:\n  width: 640\n  height: 480\n  fx: 600.0\n  fy: 600.0\n  cx: 319.5\n  cy: 239.5\n"
                     "  distortion_model: none\n", encoding="utf-8")
    return rgb_p, depth_p, rig_p


def test_a_frame_without_a_table_is_refused_in_one_line(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:480, 0:640]
    clutter = (900 + 2.0 * (xx - 320) + rng.normal(0, 30, (480, 640))).astype(np.uint16)  # no plane: a scatter
    rgb_p, depth_p, rig_p = _write(tmp_path, np.full((480, 640, 3), 180, np.uint8), clutter)
    assert_one_line_error(cli("perceive", "--rgb", rgb_p, "--depth", depth_p, "--rig", rig_p, "-o", tmp_path / "s.json"),
                          "no flat table in view", "depth.png")
    assert not (tmp_path / "s.json").exists()


def test_depth_beyond_the_working_range_is_refused(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    rgb_p, depth_p, rig_p = _write(tmp_path, np.full((480, 640, 3), 180, np.uint8), np.full((480, 640), 6000, np.uint16))
    assert_one_line_error(cli("perceive", "--rgb", rgb_p, "--depth", depth_p, "--rig", rig_p, "-o", tmp_path / "s.json"),
                          "working range", "units")


def test_intrinsics_of_another_resolution_are_refused(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    frame, _ = render(table() + _objects(), rig_vga())
    rgb_p, depth_p, rig_p = _write(tmp_path, frame.rgb, frame.depth)
    rig_p.write_text("color:\n  width: 640\n  height: 480\n  fx: 1120.0\n  fy: 1120.0\n  cx: 960.0\n  cy: 540.0\n"
                     "  distortion_model: none\n", encoding="utf-8")
    assert_one_line_error(cli("perceive", "--rgb", rgb_p, "--depth", depth_p, "--rig", rig_p, "-o", tmp_path / "s.json"),
                          "principal point", "another resolution")


def test_the_pipeline_raises_a_perception_error_without_a_table() -> None:
    frame, _ = render([Box((0.35, 0.0, 0.40), (0.10, 0.10, 0.05), WHITE)], rig_vga())  # a lamp, nothing else
    with pytest.raises(PerceptionError, match="table"):
        perceive(frame)


@pytest.mark.parametrize("joints", ["1,2,3", "a,b,c,d,e,f", "1,2,3,4,5,nan"])
def test_bad_joint_angles_are_refused_before_any_work(joints: str, tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    assert_one_line_error(cli("perceive", "--joints", joints, "-o", tmp_path / "s.json"), "--joints", "six joint angles")
    assert not (tmp_path / "s.json").exists()
