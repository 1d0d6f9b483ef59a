"""onnx-mono depth source with tiny Depth-Anything-style ONNX models."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest

from plantorv.errors import BackendUnavailableError, ConfigError, PerceptionError
from plantorv.perception.depth_onnx import OnnxMonoDepth, find_model, round_to_patch
from tests.perception.netfixtures import build_depth_model, env, make_ctx


def frame(h: int = 48, w: int = 64) -> object:
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[:, : w // 2] = 255  # left half bright
    return make_ctx(rgb).frame


def test_metric_output_in_metres_at_the_colour_size(tmp_path: Path) -> None:
    p = build_depth_model(tmp_path / "depth.onnx", static_hw=(28, 42), value=1.25)
    src = OnnxMonoDepth(model_dir=tmp_path)
    src.setup()
    assert src.processing_size(48, 64) == (28, 42)  # the model's static size wins
    d = src.depth(frame())  # type: ignore[arg-type]
    src.close()
    assert d.shape == (48, 64) and d.dtype == np.float32
    assert np.allclose(d, 1.25)
    mm = OnnxMonoDepth(model_dir=p, extra={"output_unit_m": "0.001"})
    assert np.allclose(mm.depth(frame()), 0.00125)  # type: ignore[arg-type]


def test_da3_focal_scaling(tmp_path: Path) -> None:
    build_depth_model(tmp_path / "m.onnx", static_hw=None, value=300.0)
    src = OnnxMonoDepth(model_dir=tmp_path / "m.onnx", extra={"depth_scale": "da3", "process_res": "56"})
    src.setup()
    ph, pw = src.processing_size(48, 64)
    assert (ph, pw) == (42, 56) and ph % 14 == 0 and pw % 14 == 0
    d = src.depth(frame())  # type: ignore[arg-type]
    # metric = focal_proc * pred / 300 with pred = 300, focal 100 px scaled by the mean resize ratio
    expected = 100.0 * 0.5 * (56 / 64 + 42 / 48)
    assert np.allclose(d, expected, rtol=1e-5)
    explicit = OnnxMonoDepth(model_dir=tmp_path / "m.onnx", extra={"depth_scale": "da3", "process_res": "56",
                                                                   "focal_px": "200"})
    assert np.allclose(explicit.depth(frame()), 2 * expected, rtol=1e-5)  # type: ignore[arg-type]


def test_prediction_follows_the_image_through_the_resizes(tmp_path: Path) -> None:
    build_depth_model(tmp_path / "depth.onnx", static_hw=None, value=1.0, gradient=0.1)
    d = OnnxMonoDepth(model_dir=tmp_path, extra={"process_res": "28"}).depth(frame())  # type: ignore[arg-type]
    # channel 0 normalised: white (1-0.485)/0.229 ≈ 2.25, black ≈ -2.12 → 1.225 m vs 0.788 m
    assert d[24, 2] == pytest.approx(1.0 + 0.1 * (1 - 0.485) / 0.229, abs=1e-3)
    assert d[24, 61] == pytest.approx(1.0 - 0.1 * 0.485 / 0.229, abs=1e-3)


def test_invalid_values_become_nan_and_all_invalid_is_an_error(tmp_path: Path) -> None:
    build_depth_model(tmp_path / "depth.onnx", static_hw=None, value=1.0, gradient=1.0)
    d = OnnxMonoDepth(model_dir=tmp_path, extra={"process_res": "28", "max_depth_m": "3"}).depth(frame())  # type: ignore[arg-type]
    # black side: 1 - 2.12 < 0 → NaN; white side 3.25 > max 3 → NaN; nothing valid anywhere
    assert np.isnan(d[24, 61]) and np.isnan(d[24, 2])
    build_depth_model(tmp_path / "neg.onnx", static_hw=None, value=-1.0)
    with pytest.raises(PerceptionError, match="no valid depth"):
        OnnxMonoDepth(model_dir=tmp_path / "neg.onnx", extra={"process_res": "28"}).depth(frame())  # type: ignore[arg-type]


def test_missing_and_bad_model_files(tmp_path: Path) -> None:
    with env(PLANTORV_DEPTH_MODEL=None):
        with pytest.raises(BackendUnavailableError, match="--model-dir"):
            OnnxMonoDepth().setup()
        assert "--model-dir" in (OnnxMonoDepth.check_available() or "")
    with pytest.raises(BackendUnavailableError, match="does not exist"):
        find_model(tmp_path / "missing.onnx")
    (tmp_path / "a.onnx").write_bytes(b"junk")
    (tmp_path / "b.onnx").write_bytes(b"junk")
    with pytest.raises(BackendUnavailableError, match=r"expected depth.onnx .* found a.onnx, b.onnx"):
        find_model(tmp_path)
    with pytest.raises(BackendUnavailableError, match="a.onnx is not a loadable ONNX model"):
        OnnxMonoDepth(model_dir=tmp_path / "a.onnx").setup()
    # a model with the wrong input layout
    wrong = tmp_path / "w"
    wrong.mkdir()
    m = onnx.helper.make_model(onnx.helper.make_graph(
        [onnx.helper.make_node("Identity", ["x"], ["y"])], "g",
        [onnx.helper.make_tensor_value_info("x", onnx.TensorProto.FLOAT, [4])],
        [onnx.helper.make_tensor_value_info("y", onnx.TensorProto.FLOAT, [4])]),
        opset_imports=[onnx.helper.make_opsetid("", 17)])
    m.ir_version = 8
    onnx.save(m, str(wrong / "depth.onnx"))
    with pytest.raises(BackendUnavailableError, match=r"expected \(1, 3, H, W\)"):
        OnnxMonoDepth(model_dir=wrong).setup()
    with env(PLANTORV_DEPTH_MODEL=str(build_depth_model(tmp_path / "ok.onnx"))):
        assert OnnxMonoDepth.check_available() is None


def test_bad_options() -> None:
    with pytest.raises(ConfigError, match="depth_scale"):
        OnnxMonoDepth(extra={"depth_scale": "inches"})
    with pytest.raises(ConfigError, match="process_res"):
        OnnxMonoDepth(extra={"process_res": "3"})
    assert round_to_patch(500) == 504 and round_to_patch(3) == 14
