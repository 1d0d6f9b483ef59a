"""Test doubles for the network/model perception backends: real HTTP servers on 127.0.0.1, tiny ONNX models.

``FakeServer`` (the one test server, from tests/netserver.py) is a ``ThreadingHTTPServer`` on port 0. A *script* turns
each recorded request into a :class:`Reply`; every request is kept in ``server.requests``.
The ONNX builders make models with ``onnx.helper`` that follow the public SAM / Depth Anything I/O
layouts with deterministic maths, so the whole pre/post-processing path runs for real.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.perception.base import BackendOptions, FrameContext

# -- HTTP: the one test server lives in tests/netserver.py -----------------------------------------
from tests.netserver import FakeServer, Reply, Request, Script, sequence  # noqa: F401 - re-exported
from tests.netserver import openai_chat as openai_reply  # noqa: F401


def anthropic_reply(text: str) -> Reply:
    return Reply(200, {"id": "msg", "type": "message", "role": "assistant",
                       "content": [{"type": "text", "text": text}], "stop_reason": "end_turn"})


def request_text(req: Request) -> str:
    """The prompt text in an OpenAI or Anthropic request body."""
    content = req.body["messages"][0]["content"]
    return "".join(part.get("text", "") for part in content if part.get("type") == "text")


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def fast_options(url: str | None, tmp: Path, **extra: str) -> dict[str, Any]:
    """BackendOptions fields with tiny timeouts and backoffs (tests must stay fast)."""
    return {
        "endpoint": url,
        "model": "test-model",
        "api_key_env": "PLANTORV_TEST_KEY",
        "timeout_s": 0.5,
        "max_retries": 2,
        "concurrency": 3,
        "cache_dir": tmp / "cache",
        "extra": {"backoff_s": "0.001", "backoff_max_s": "0.01", "retry_after_cap_s": "0.05", **extra},
    }


def options(url: str | None, tmp: Path, **extra: str) -> BackendOptions:
    return BackendOptions(**fast_options(url, tmp, **extra))


# -- frames -------------------------------------------------------------------------------------


def make_ctx(rgb: np.ndarray, labels: tuple[str, ...] | None = None) -> FrameContext:
    h, w = rgb.shape[:2]
    cam = CameraIntrinsics(width=w, height=h, fx=100.0, fy=100.0, cx=w / 2, cy=h / 2)
    rig = RGBDRig(color=cam)
    depth = np.full((h, w), 800, dtype=np.uint16)
    frame = RGBDFrame(rig=rig, rgb=rgb, depth=depth)
    dm = frame.depth_m()
    pts = np.zeros((h, w, 3), dtype=np.float32)
    return FrameContext(frame=frame, depth_m=dm, points_camera=pts, labels=labels)


def blocks_image(h: int = 48, w: int = 64) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Dark background with a red, a green and a blue block on a 4-px grid, and a tiny red speck."""
    rgb = np.full((h, w, 3), 20, dtype=np.uint8)
    masks: dict[str, np.ndarray] = {}
    for name, colour, (y0, y1, x0, x1) in (
        ("red", (220, 30, 30), (8, 24, 8, 24)),
        ("green", (30, 200, 40), (8, 28, 36, 56)),
        ("blue", (30, 40, 220), (32, 44, 12, 40)),
    ):
        rgb[y0:y1, x0:x1] = colour
        m = np.zeros((h, w), dtype=bool)
        m[y0:y1, x0:x1] = True
        masks[name] = m
    rgb[40:44, 52:56] = (220, 30, 30)  # same colour as red, far away: an island SAM's cleaning removes
    return rgb, masks


# -- ONNX ---------------------------------------------------------------------------------------


def _save(graph: onnx.GraphProto, path: Path) -> Path:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


def _const(name: str, value: np.ndarray) -> onnx.NodeProto:
    return helper.make_node("Constant", [], [name], value=numpy_helper.from_array(value, name=name))


def build_sam_encoder(path: Path, side: int = 64, grid: int = 16, layout: str = "nchw") -> Path:
    """'Encoder': average-pools the (normalised) image into a 1×3×grid×grid embedding."""
    k = side // grid
    nodes: list[onnx.NodeProto] = []
    if layout == "nchw":
        inp = helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, side, side])
        src = "image"
    else:  # HWC uint8 raw pixels, normalised inside (as some exports do)
        inp = helper.make_tensor_value_info("input_image", TensorProto.UINT8, [side, side, 3])
        nodes += [
            helper.make_node("Cast", ["input_image"], ["f"], to=TensorProto.FLOAT),
            _const("mean", np.array([123.675, 116.28, 103.53], dtype=np.float32)),
            _const("std", np.array([58.395, 57.12, 57.375], dtype=np.float32)),
            helper.make_node("Sub", ["f", "mean"], ["c"]),
            helper.make_node("Div", ["c", "std"], ["n"]),
            helper.make_node("Transpose", ["n"], ["t"], perm=[2, 0, 1]),
            _const("ax0", np.array([0], dtype=np.int64)),
            helper.make_node("Unsqueeze", ["t", "ax0"], ["nchw"]),
        ]
        src = "nchw"
    nodes.append(helper.make_node("AveragePool", [src], ["image_embeddings"], kernel_shape=[k, k], strides=[k, k]))
    out = helper.make_tensor_value_info("image_embeddings", TensorProto.FLOAT, [1, 3, grid, grid])
    return _save(helper.make_graph(nodes, "enc", [inp], [out]), path)


def build_sam_decoder(path: Path, side: int = 64, grid: int = 16, batched: bool = True, tokens: int = 4) -> Path:
    """'Decoder': for each prompt's first point, logits = k_i clip(tau_i - ||emb(p) - emb(point)||², ±1).

    Token 0 (single-mask, dropped by the generator), token 1 steep (stable), token 2 shallow
    (unstable: fails the stability filter), token 3 with a low predicted IoU. Logits are upsampled to
    the padded S×S frame, cropped to the image's share of it and resized to ``orig_im_size``.
    """
    b = "B" if batched else 1
    inputs = [
        helper.make_tensor_value_info("image_embeddings", TensorProto.FLOAT, [1, 3, grid, grid]),
        helper.make_tensor_value_info("point_coords", TensorProto.FLOAT, [b, "N", 2]),
        helper.make_tensor_value_info("point_labels", TensorProto.FLOAT, [b, "N"]),
        helper.make_tensor_value_info("mask_input", TensorProto.FLOAT, [b, 1, 4 * grid, 4 * grid]),
        helper.make_tensor_value_info("has_mask_input", TensorProto.FLOAT, [1]),
        helper.make_tensor_value_info("orig_im_size", TensorProto.FLOAT, [2]),
    ]
    ks = np.array([20.0, 40.0, 0.5, 40.0][:tokens], dtype=np.float32).reshape(1, tokens, 1, 1)
    taus = np.array([1.0, 1.0, 1.0, 1.0][:tokens], dtype=np.float32).reshape(1, tokens, 1, 1)
    ious = np.array([0.9, 0.97, 0.96, 0.3][:tokens], dtype=np.float32).reshape(1, tokens)
    i64 = lambda name, v: _const(name, np.array(v, dtype=np.int64))  # noqa: E731
    nodes = [
        # first point of each prompt → embedding-grid index (y, x)
        i64("s0", [0]), i64("s1", [1]), i64("ax1", [1]),
        helper.make_node("Slice", ["point_coords", "s0", "s1", "ax1"], ["p0"]),  # (B,1,2)
        helper.make_node("Squeeze", ["p0", "ax1"], ["pxy"]),  # (B,2) x,y
        _const("gscale", np.array([grid / side], dtype=np.float32)),
        helper.make_node("Mul", ["pxy", "gscale"], ["g"]),
        helper.make_node("Floor", ["g"], ["gf"]),
        _const("gmax", np.array([grid - 1], dtype=np.float32)),
        _const("gmin", np.array([0], dtype=np.float32)),
        helper.make_node("Clip", ["gf", "gmin", "gmax"], ["gc"]),
        helper.make_node("Cast", ["gc"], ["gi"], to=TensorProto.INT64),
        i64("rev_s", [-1]), i64("rev_e", [-3]), i64("rev_ax", [1]), i64("rev_st", [-1]),
        helper.make_node("Slice", ["gi", "rev_s", "rev_e", "rev_ax", "rev_st"], ["yx"]),  # (B,2) y,x
        # embedding as (E, E, C), gather the point features
        i64("ax0", [0]),
        helper.make_node("Squeeze", ["image_embeddings", "ax0"], ["emb3"]),  # (C,E,E)
        helper.make_node("Transpose", ["emb3"], ["embhwc"], perm=[1, 2, 0]),  # (E,E,C)
        helper.make_node("GatherND", ["embhwc", "yx"], ["feat"]),  # (B,C)
        i64("ax23", [2, 3]),
        helper.make_node("Unsqueeze", ["feat", "ax23"], ["feat4"]),  # (B,C,1,1)
        helper.make_node("Sub", ["image_embeddings", "feat4"], ["diff"]),  # (B,C,E,E)
        helper.make_node("Mul", ["diff", "diff"], ["sq"]),
        helper.make_node("ReduceSum", ["sq", "ax1"], ["dist"], keepdims=1),  # (B,1,E,E)
        _const("tau", taus), _const("k", ks),
        helper.make_node("Sub", ["tau", "dist"], ["margin_raw"]),  # (B,T,E,E)
        _const("m_lo", np.array(-1.0, dtype=np.float32)), _const("m_hi", np.array(1.0, dtype=np.float32)),
        helper.make_node("Clip", ["margin_raw", "m_lo", "m_hi"], ["margin"]),  # symmetric: edges stay put
        helper.make_node("Mul", ["margin", "k"], ["low"]),
        # upsample to the padded S×S frame, crop the image's share, resize to orig_im_size
        helper.make_node("Shape", ["low"], ["lshape"]),
        i64("z", [0]), i64("two", [2]),
        helper.make_node("Slice", ["lshape", "z", "two"], ["bt"]),
        i64("ss", [side, side]),
        helper.make_node("Concat", ["bt", "ss"], ["size_s"], axis=0),
        helper.make_node("Resize", ["low", "", "", "size_s"], ["up"], mode="linear"),
        helper.make_node("ReduceMax", ["orig_im_size"], ["mx"], keepdims=1),
        _const("sidef", np.array([float(side)], dtype=np.float32)),
        helper.make_node("Div", ["sidef", "mx"], ["sc"]),
        helper.make_node("Mul", ["orig_im_size", "sc"], ["hw_s"]),
        helper.make_node("Round", ["hw_s"], ["hw_r"]),
        helper.make_node("Cast", ["hw_r"], ["hw_i"], to=TensorProto.INT64),
        i64("zz", [0, 0]), i64("ax_hw", [2, 3]),
        helper.make_node("Slice", ["up", "zz", "hw_i", "ax_hw"], ["cropped"]),
        helper.make_node("Cast", ["orig_im_size"], ["orig_i"], to=TensorProto.INT64),
        helper.make_node("Concat", ["bt", "orig_i"], ["size_o"], axis=0),
        helper.make_node("Resize", ["cropped", "", "", "size_o"], ["masks"], mode="linear"),
        # iou predictions: constant per token, one row per prompt
        helper.make_node("ReduceSum", ["pxy", "ax1"], ["bsum"], keepdims=1),  # (B,1)
        _const("zero", np.array([0.0], dtype=np.float32)),
        helper.make_node("Mul", ["bsum", "zero"], ["bz"]),
        _const("iou_c", ious),
        helper.make_node("Add", ["bz", "iou_c"], ["iou_predictions"]),
        helper.make_node("Identity", ["low"], ["low_res_masks"]),
    ]
    outputs = [
        helper.make_tensor_value_info("masks", TensorProto.FLOAT, [b, tokens, "H", "W"]),
        helper.make_tensor_value_info("iou_predictions", TensorProto.FLOAT, [b, tokens]),
        helper.make_tensor_value_info("low_res_masks", TensorProto.FLOAT, [b, tokens, grid, grid]),
    ]
    return _save(helper.make_graph(nodes, "dec", inputs, outputs), path)


def build_depth_model(path: Path, static_hw: tuple[int, int] | None = (28, 42), value: float = 2.0,
                      gradient: float = 0.0) -> Path:
    """Depth-Anything-style model: (1,3,H,W) → (1,H,W) = value + gradient · (mean of channel 0).

    With ``gradient=0`` the prediction is the constant ``value`` (checks units and scaling); a
    non-zero gradient makes it follow the image (checks the resize path).
    """
    dims: list[int | str] = [1, 3, *(static_hw or ("H", "W"))]
    inp = helper.make_tensor_value_info("pixel_values", TensorProto.FLOAT, dims)
    nodes = [
        _const("s0", np.array([0], dtype=np.int64)), _const("s1", np.array([1], dtype=np.int64)),
        _const("ax", np.array([1], dtype=np.int64)),
        helper.make_node("Slice", ["pixel_values", "s0", "s1", "ax"], ["c0"]),  # (1,1,H,W)
        helper.make_node("Squeeze", ["c0", "ax"], ["c"]),  # (1,H,W)
        _const("g", np.array([gradient], dtype=np.float32)),
        _const("v", np.array([value], dtype=np.float32)),
        helper.make_node("Mul", ["c", "g"], ["cg"]),
        helper.make_node("Add", ["cg", "v"], ["predicted_depth"]),
    ]
    out = helper.make_tensor_value_info("predicted_depth", TensorProto.FLOAT, [1, *(static_hw or ("H", "W"))])
    return _save(helper.make_graph(nodes, "depth", [inp], [out]), path)


@contextmanager
def env(**values: str | None) -> Iterator[None]:
    import os

    old = {k: os.environ.get(k) for k in values}
    try:
        for k, v in values.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
