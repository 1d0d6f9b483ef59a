"""Geometric segmentation and the whole embedded pipeline on synthetic scenes (small renders)."""

from __future__ import annotations

import numpy as np
import pytest

from plantorv.evaluation.simscore import render_demo, score
from plantorv.perception.pipeline import perceive
from tests.perception.perception_core_synth import demo_objects, frame_of, small_rig


def _owner(inst: np.ndarray, mask: np.ndarray) -> tuple[int, float]:
    ids, counts = np.unique(inst[mask], return_counts=True)
    k = int(ids[np.argmax(counts)])
    iou = float(np.logical_and(inst == k, mask).sum() / np.logical_or(inst == k, mask).sum())
    return k, iou


@pytest.fixture(scope="module")
def synth() -> tuple[object, dict[str, np.ndarray]]:
    return frame_of(demo_objects(), small_rig(480, 270))


def test_block_in_tray_and_stack_are_separate_objects(synth: tuple) -> None:
    frame, truth = synth
    objs = demo_objects()
    scene = perceive(frame, labels=[o.name for o in objs])
    found = {}
    for o in scene.objects:
        k, iou = _owner(truth["inst"], o.mask.decode())
        found.setdefault(k, []).append((iou, o))
    names = [o.name for o in objs]
    for name in ("Blue tray", "Green block", "Yellow block", "Purple block", "Orange cylinder", "White block"):
        k = names.index(name)
        assert k in found, f"{name} not found"
        iou, o = max(found[k], key=lambda t: t[0])
        assert iou > 0.6, (name, iou)
        assert o.tag == name
    blue = max(found[names.index("Blue tray")], key=lambda t: t[0])[1]
    assert blue.attributes.shape == "tray"
    # The tray's floor is part of its mask: the grasp point (floor centre) lies inside the mask.
    u, v = (round(c) for c in blue.grasp_px)
    assert blue.mask.decode()[v, u]
    # The lower block of the stack rests on the table, the upper one on it (base-frame boxes).
    yellow = max(found[names.index("Yellow block")], key=lambda t: t[0])[1]
    purple = max(found[names.index("Purple block")], key=lambda t: t[0])[1]
    y_top = yellow.position_base_m[2] + yellow.size_m[2] / 2
    p_bottom = purple.position_base_m[2] - purple.size_m[2] / 2
    assert abs(y_top - 0.05) < 0.006 and abs(p_bottom - 0.05) < 0.006
    assert abs(yellow.position_base_m[2] - yellow.size_m[2] / 2) < 0.006


def test_grasp_point_is_the_top_face_centre(synth: tuple) -> None:
    frame, truth = synth
    scene = perceive(frame)
    errs_px, errs_mm = [], []
    for o in scene.objects:
        k, iou = _owner(truth["inst"], o.mask.decode())
        if iou < 0.6:
            continue
        px, z = truth["tops"][k]
        errs_px.append(np.hypot(o.grasp_px[0] - px[0], o.grasp_px[1] - px[1]))
        errs_mm.append(abs(o.grasp_depth_mm - z * 1000))
    assert len(errs_px) >= 6
    assert np.median(errs_px) < 1.5 and np.median(errs_mm) < 2.0


def test_bbox_center_ablation_records_its_method(synth: tuple) -> None:
    frame, _ = synth
    scene = perceive(frame, depth_method="bbox-center")
    assert scene.objects and all(o.depth_method == "bbox-center" for o in scene.objects)
    assert scene.provenance.depth_method == "bbox-center"


@pytest.mark.parametrize("demo", ["trays", "colors"])
def test_sim_demo_recall_and_tags(demo: str) -> None:
    frame, truth, labels, source = render_demo(demo, scale=0.5)
    scene = perceive(frame, labels=labels, source=source)
    s = score(scene, truth)
    assert s.recall == 1.0, [(m.gt_name, m.iou) for m in s.matches if m.pred_id is None]
    assert s.tag_accuracy == 1.0
    assert scene.provenance.source == f"sim:demo:{demo}"
    trays = [o for o in scene.objects if o.attributes.shape == "tray"]
    assert len(trays) == sum(1 for g in truth.objects if g.kind == "tray")
    assert np.median(s.errors("grasp_px_err")) < 3.0
    assert np.median(s.errors("grasp_depth_err_mm")) < 5.0


def _faces_case(thin_colour: tuple[float, float, float], thin_x0: int) -> np.ndarray:
    """A 40 x 40 mm block top (label 1) and a 10 mm wide strip (label 2) beside it, 1 px = 1 mm."""
    from plantorv.perception.segmenters.geometric_surface import absorb_faces

    labels = np.zeros((60, 80), np.int32)
    labels[10:50, 10:50] = 1
    labels[10:50, thin_x0:thin_x0 + 10] = 2
    yy, xx = np.mgrid[0:60, 0:80].astype(np.float32)
    ab = np.stack([xx / 1000.0, yy / 1000.0], axis=-1)
    h = np.where(labels == 1, 0.04, 0.03).astype(np.float32)
    feat = np.zeros((60, 80, 3), np.float32)
    feat[labels == 1] = (0.3, 0.3, 0.05)
    feat[labels == 2] = thin_colour
    return absorb_faces(labels, h, ab, feat, {}, same_color=0.09)


def test_a_thin_face_of_an_objects_colour_against_it_joins_it() -> None:
    # ucn_000003 of the real frames: a fragment cut from its object was an object of its own.
    assert set(np.unique(_faces_case((0.3, 0.3, 0.05), 50))) == {0, 1}
    assert set(np.unique(_faces_case((0.6, 0.2, 0.05), 50))) == {0, 1, 2}  # another colour: an object
    assert set(np.unique(_faces_case((0.3, 0.3, 0.05), 62))) == {0, 1, 2}  # not touching it
