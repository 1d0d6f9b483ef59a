"""``onnx-mono``: metric depth from the colour image alone, with a user-supplied ONNX model.

For Depth-Anything-style exports: one input ``(1, 3, H, W)`` float, RGB, ImageNet mean/std; one output
of relative-to-metric depth ``(1, H, W)``, ``(1, 1, H, W)`` or ``(H, W)``.

Model file: ``--model-dir`` pointing at an ``.onnx`` file, or at a directory holding ``depth.onnx`` (or
exactly one ``*.onnx``); default ``$PLANTORV_DEPTH_MODEL``. ``extra["depth_model"]`` names the file.

Processing size: the model's static H×W when its metadata has one; for dynamic axes the image is
resized so its longest side is ``extra["process_res"]`` (default 504, DA3's "upper bound" resize),
each side rounded to a multiple of 14 (the ViT patch). The prediction is resized back to the colour
size bilinearly.

Units, ``extra["depth_scale"]``:

- ``metric`` (default; Depth Anything V2 metric): the output is depth in metres, times
  ``extra["output_unit_m"]`` (default 1; e.g. 0.001 for a model that outputs millimetres).
- ``da3`` (Depth Anything 3 metric): metres = focal_px × prediction / 300, where focal_px is the colour
  camera's mean of fx and fy (or ``extra["focal_px"]``) scaled to the processing resolution by the mean
  of the x and y resize ratios — the rule of the DA3 reference code.

Invalid (non-finite, ≤ 0, or beyond ``extra["max_depth_m"]`` when given) becomes NaN.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np

from plantorv.backend import Backend
from plantorv.errors import BackendUnavailableError, ConfigError, PerceptionError
from plantorv.logs import get_logger
from plantorv.model.frame import RGBDFrame
from plantorv.perception.base import BackendOptions
from plantorv.perception.vlm.options import extra_float, extra_int, options_from

log = get_logger("perception")

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
PATCH = 14
DA3_FOCAL_DIVISOR = 300.0
MODEL_ENV = "PLANTORV_DEPTH_MODEL"
SCALES = ("metric", "da3")


def find_model(path: Path | None, name: str | None = None) -> Path:
    if path is None:
        raise BackendUnavailableError(f"onnx-mono needs --model-dir with a depth .onnx file (or set {MODEL_ENV})")
    p = Path(path)
    if p.is_file():
        return p
    if not p.is_dir():
        raise BackendUnavailableError(f"onnx-mono model {p} does not exist; pass a .onnx file or a directory with depth.onnx")
    if name:
        if not (p / name).is_file():
            raise BackendUnavailableError(f"onnx-mono: {p / name} does not exist")
        return p / name
    if (p / "depth.onnx").is_file():
        return p / "depth.onnx"
    files = sorted(p.glob("*.onnx"))
    if len(files) == 1:
        return files[0]
    found = ", ".join(f.name for f in files) or "no .onnx files"
    raise BackendUnavailableError(f"onnx-mono: expected depth.onnx (or a single .onnx) in {p}, found {found}")


def round_to_patch(x: float) -> int:
    return max(PATCH, round(x / PATCH) * PATCH)


class OnnxMonoDepth(Backend):
    name: ClassVar[str] = "onnx-mono"

    def __init__(self, options: BackendOptions | None = None, **fields: Any) -> None:
        o = options_from(options, fields, self.name)
        self.options = o
        self.scale_mode = o.extra.get("depth_scale", "metric")
        if self.scale_mode not in SCALES:
            raise ConfigError(f"onnx-mono: depth_scale must be one of {', '.join(SCALES)}, got {self.scale_mode!r}")
        self.process_res = extra_int(o, "process_res", 504, self.name)
        self.output_unit_m = extra_float(o, "output_unit_m", 1.0, self.name)
        self.focal_px = extra_float(o, "focal_px", 0.0, self.name) or None
        self.max_depth_m = extra_float(o, "max_depth_m", 0.0, self.name) or None
        if self.process_res < PATCH or self.output_unit_m <= 0:
            raise ConfigError(f"onnx-mono: process_res must be ≥ {PATCH} and output_unit_m > 0")
        self._session: Any = None

    @classmethod
    def check_available(cls, options: BackendOptions | None = None) -> str | None:
        given = options.model_dir if options is not None else None
        env = str(given) if given else os.environ.get(MODEL_ENV)
        if not env:
            return f"needs --model-dir with a metric depth .onnx (or set {MODEL_ENV})"
        try:
            find_model(Path(env))
        except BackendUnavailableError as exc:
            return str(exc)
        return None

    def setup(self) -> None:
        if self._session is not None:
            return
        import onnxruntime as ort

        env = os.environ.get(MODEL_ENV)
        path = find_model(self.options.model_dir or (Path(env) if env else None), self.options.extra.get("depth_model"))
        try:
            sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        except Exception as exc:  # onnxruntime's own exception types
            raise BackendUnavailableError(f"{path} is not a loadable ONNX model ({' '.join(str(exc).split())[:160]})") from exc
        inp = sess.get_inputs()[0]
        shape = list(inp.shape)
        if len(shape) != 4 or shape[1] != 3:
            raise BackendUnavailableError(f"onnx-mono: {path.name} input {inp.name} has shape {shape}; expected (1, 3, H, W)")
        self._static = (shape[2], shape[3]) if all(isinstance(s, int) and s > 0 for s in shape[2:]) else None
        self._input = inp.name
        self._session = sess
        log.info(f"onnx-mono: {path.name}, input {shape}, scale {self.scale_mode}")

    def close(self) -> None:
        self._session = None

    def processing_size(self, height: int, width: int) -> tuple[int, int]:
        """(h, w) the model runs at."""
        if self._static is not None:
            return int(self._static[0]), int(self._static[1])
        s = self.process_res / float(max(height, width))
        return round_to_patch(height * s), round_to_patch(width * s)

    def depth(self, frame: RGBDFrame) -> np.ndarray:
        if self._session is None:
            self.setup()
        rgb = frame.rgb
        h, w = rgb.shape[:2]
        ph, pw = self.processing_size(h, w)
        x = cv2.resize(rgb, (pw, ph), interpolation=cv2.INTER_CUBIC).astype(np.float32) / 255.0
        x = ((x - IMAGENET_MEAN) / IMAGENET_STD).transpose(2, 0, 1)[None]
        out = np.asarray(self._session.run(None, {self._input: np.ascontiguousarray(x, dtype=np.float32)})[0])
        pred = np.squeeze(out).astype(np.float32)
        if pred.ndim != 2:
            raise PerceptionError(f"onnx-mono: the model output has shape {out.shape}; expected one depth map")
        pred = np.asarray(cv2.resize(pred, (w, h), interpolation=cv2.INTER_LINEAR), dtype=np.float32)
        if self.scale_mode == "da3":
            c = frame.rig.color
            focal = self.focal_px or 0.5 * (c.fx + c.fy)
            focal_proc = focal * 0.5 * (pw / w + ph / h)
            metres = focal_proc * pred / DA3_FOCAL_DIVISOR
        else:
            metres = pred * self.output_unit_m
        invalid = ~np.isfinite(metres) | (metres <= 0)
        if self.max_depth_m is not None:
            invalid |= metres > self.max_depth_m
        metres = metres.astype(np.float32)
        metres[invalid] = np.nan
        if invalid.all():
            raise PerceptionError("onnx-mono: the model predicted no valid depth for this frame; check the model and depth_scale")
        return metres
