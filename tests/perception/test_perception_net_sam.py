"""sam-onnx end to end with tiny ONNX encoder/decoder models in the public SAM I/O layout."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.errors import BackendUnavailableError, ConfigError
from plantorv.perception.segmenters import sam_amg
from plantorv.perception.segmenters.sam_onnx import SamOnnxSegmenter, find_models
from tests.perception.netfixtures import blocks_image, build_sam_decoder, build_sam_encoder, env, make_ctx

AMG = {"points_per_side": "8", "points_per_batch": "5", "min_mask_region_area": "20"}


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def model_dir(tmp: Path, *, batched: bool = True, layout: str = "nchw", enc_name: str = "encoder.onnx",
              dec_name: str = "decoder.onnx") -> Path:
    d = tmp / "sam"
    d.mkdir(exist_ok=True)
    build_sam_encoder(d / enc_name, layout=layout)
    build_sam_decoder(d / dec_name, batched=batched)
    return d


def check_blocks(segs: list, masks: dict[str, np.ndarray]) -> None:
    for name in ("red", "green", "blue"):
        best = max(iou(s.mask, masks[name]) for s in segs)
        assert best > 0.97, (name, best)
    # background + 3 blocks; duplicates from many grid points were suppressed by NMS
    assert len(segs) == 4
    red = max(segs, key=lambda s: iou(s.mask, masks["red"]))
    assert not red.mask[40:44, 52:56].any()  # the small same-colour island was removed
    assert all(0.0 < s.score <= 1.0 for s in segs)


@pytest.mark.parametrize("batched", [True, False])
def test_amg_end_to_end(tmp_path: Path, batched: bool) -> None:
    rgb, masks = blocks_image()
    seg = SamOnnxSegmenter(model_dir=model_dir(tmp_path, batched=batched), extra=AMG)
    seg.setup()
    assert seg.batched is batched and seg.layout == "nchw" and seg.side == 64
    out = seg.segment(make_ctx(rgb))
    seg.close()
    check_blocks(out, masks)


def test_hwc_uint8_encoder_and_public_file_names(tmp_path: Path) -> None:
    rgb, masks = blocks_image()
    d = model_dir(tmp_path, layout="hwc", enc_name="vit_b_encoder.onnx", dec_name="mobile_sam.onnx")
    assert find_models(d) == (d / "vit_b_encoder.onnx", d / "mobile_sam.onnx")
    seg = SamOnnxSegmenter(model_dir=d, extra=AMG)
    seg.setup()
    assert seg.layout == "hwc"
    check_blocks(seg.segment(make_ctx(rgb)), masks)


def test_masks_come_back_at_the_colour_size(tmp_path: Path) -> None:
    rgb, masks = blocks_image()
    big = cv2.resize(rgb, (128, 96), interpolation=cv2.INTER_NEAREST)
    seg = SamOnnxSegmenter(model_dir=model_dir(tmp_path), extra={**AMG, "max_side": "64"})
    out = seg.segment(make_ctx(big))  # setup() on first use
    assert all(s.mask.shape == (96, 128) for s in out)
    red_big = cv2.resize(masks["red"].astype(np.uint8), (128, 96), interpolation=cv2.INTER_NEAREST).astype(bool)
    assert max(iou(s.mask, red_big) for s in out) > 0.95


def test_filters_drop_everything_when_thresholds_are_strict(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    strict = SamOnnxSegmenter(model_dir=model_dir(tmp_path), extra={**AMG, "pred_iou_thresh": "0.99"})
    assert strict.segment(make_ctx(rgb)) == []
    # token 2 (shallow logits) passes the IoU filter but never the stability filter
    loose = SamOnnxSegmenter(model_dir=model_dir(tmp_path), extra={**AMG, "pred_iou_thresh": "0.95",
                                                                   "stability_score_thresh": "0.0"})
    assert len(loose.segment(make_ctx(rgb))) >= 4


def test_missing_model_dir_and_files(tmp_path: Path) -> None:
    with env(PLANTORV_SAM_MODEL_DIR=None):
        with pytest.raises(BackendUnavailableError, match="--model-dir"):
            SamOnnxSegmenter().setup()
        assert "--model-dir" in (SamOnnxSegmenter.check_available() or "")
    with pytest.raises(BackendUnavailableError, match="does not exist"):
        SamOnnxSegmenter(model_dir=tmp_path / "nope").setup()
    d = tmp_path / "only_dec"
    d.mkdir()
    build_sam_decoder(d / "decoder.onnx")
    with pytest.raises(BackendUnavailableError, match=r"no encoder in .*encoder.onnx"):
        SamOnnxSegmenter(model_dir=d).setup()
    e = tmp_path / "only_enc"
    e.mkdir()
    build_sam_encoder(e / "encoder.onnx")
    with pytest.raises(BackendUnavailableError, match=r"no decoder in .*decoder.onnx"):
        SamOnnxSegmenter(model_dir=e).setup()
    (e / "decoder.onnx").write_bytes(b"not an onnx file")
    with pytest.raises(BackendUnavailableError, match=r"decoder.onnx is not a loadable ONNX model"):
        SamOnnxSegmenter(model_dir=e).setup()
    with env(PLANTORV_SAM_MODEL_DIR=str(model_dir(tmp_path))):
        assert SamOnnxSegmenter.check_available() is None
    # with the run's options, availability sees --model-dir (issue #16), not only the environment
    from plantorv import registry
    from plantorv.perception.base import BackendOptions

    spec = registry.get_spec("segmenter", "sam-onnx")
    with env(PLANTORV_SAM_MODEL_DIR=None):
        assert registry.availability(spec, BackendOptions(model_dir=model_dir(tmp_path))) is None
        assert "does not exist" in (registry.availability(spec, BackendOptions(model_dir=tmp_path / "nope")) or "")
        assert "--model-dir" in (registry.availability(spec) or "")


def test_decoder_with_the_wrong_layout(tmp_path: Path) -> None:
    d = tmp_path / "wrong"
    d.mkdir()
    build_sam_encoder(d / "encoder.onnx")
    build_sam_encoder(d / "decoder.onnx")  # an encoder where the decoder should be
    with pytest.raises(BackendUnavailableError, match="lacks input.*point_coords"):
        SamOnnxSegmenter(model_dir=d).setup()


def test_bad_options() -> None:
    with pytest.raises(ConfigError, match="points_per_side"):
        SamOnnxSegmenter(extra={"points_per_side": "many"})
    with pytest.raises(ConfigError, match="unknown option"):
        SamOnnxSegmenter(modeldir="x")


def test_amg_maths() -> None:
    g = sam_amg.point_grid(2)
    assert np.allclose(g, [[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])
    logits = np.stack([np.full((4, 4), 5.0), np.linspace(-2, 2, 16).reshape(4, 4)])
    s = sam_amg.stability_scores(logits, 0.0, 1.0)
    assert s[0] == 1.0 and s[1] == pytest.approx(4 / 12)
    boxes = np.array([[0, 0, 9, 9], [1, 1, 10, 10], [20, 20, 30, 30]], float)
    assert sam_amg.box_nms(boxes, np.array([0.5, 0.9, 0.1]), 0.5).tolist() == [1, 2]
    m = np.zeros((10, 10), bool)
    m[1:8, 1:8] = True
    m[4, 4] = False  # a 1-px hole
    m[9, 9] = True  # a 1-px island
    cleaned, changed = sam_amg.clean_mask(m, 3)
    assert changed and cleaned[4, 4] and not cleaned[9, 9] and cleaned.sum() == 49
    only_small = np.zeros((10, 10), bool)
    only_small[0, 0] = only_small[5, 5] = only_small[5, 6] = True
    kept, _ = sam_amg.remove_small_regions(only_small, 10, "islands")
    assert kept.sum() == 2  # every island small: the largest is kept
    assert sam_amg.mask_boxes(np.zeros((1, 3, 3), bool)).tolist() == [[0, 0, 0, 0]]
