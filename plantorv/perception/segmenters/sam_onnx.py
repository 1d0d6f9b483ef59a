"""``sam-onnx``: SAM-family automatic mask generation with user-supplied ONNX encoder + decoder.

Model directory (``--model-dir``, default ``$PLANTORV_SAM_MODEL_DIR``): the encoder is ``encoder.onnx`` or the one ``*.onnx`` whose name
contains "encoder" (``vit_b_encoder.onnx``, ``sam_vit_b_01ec64.encoder.onnx``); the decoder is
``decoder.onnx``, else the one whose name contains "decoder", else the one remaining ``*.onnx`` (the
public ``mobile_sam.onnx`` / ``sam_onnx_example.onnx`` decoder exports). ``extra["encoder"]`` /
``extra["decoder"]`` name the files explicitly.

Encoder input, detected from the model's input metadata: ``(1, 3, S, S)`` float → the image resized so
its longest side is S, normalised with SAM's pixel mean/std, padded bottom-right (the official
layout); ``(S, S, 3)`` or ``(1, S, S, 3)`` → raw pixels (uint8 or float 0..255) resized and padded,
for exports that normalise inside the graph. S comes from the metadata (1024 when dynamic).
Encoder output: ``image_embeddings`` (or its first output).

Decoder (the public SAM ONNX layout): inputs ``image_embeddings``, ``point_coords`` (B, N, 2) in the
S-frame, ``point_labels`` (B, N), ``mask_input`` (B, 1, 4E, 4E), ``has_mask_input`` (1,),
``orig_im_size`` (2,); outputs ``masks`` (B, K, H, W) logits at ``orig_im_size``, ``iou_predictions``
(B, K), ``low_res_masks``. Each grid point is one prompt ``[point, padding point]`` with labels
``[1, -1]``. When the decoder's batch axis is dynamic, ``points_per_batch`` prompts go in one run;
otherwise one run per prompt. With K = 4 (multimask export) the first, single-mask token is dropped,
as SAM's generator uses the three multimask outputs.

Filtering (SAM's defaults, overridable in ``extra``): ``points_per_side`` 32, ``points_per_batch`` 16,
``pred_iou_thresh`` 0.88, ``stability_score_thresh`` 0.95, ``stability_score_offset`` 1.0,
``box_nms_thresh`` 0.7 (applied incrementally per batch so memory stays bounded by the number of kept
masks), ``min_mask_region_area`` 100 px (holes filled and islands dropped, then NMS again preferring
unchanged masks). Work happens on the colour image downscaled so its longest side is at most
``max_side`` (1024); masks are resized back to the colour size.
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
from plantorv.perception.base import BackendOptions, FrameContext, Segment
from plantorv.perception.filters import FilterConfig
from plantorv.perception.segmenters import sam_amg
from plantorv.perception.vlm.options import extra_float, extra_int, options_from

log = get_logger("perception")

PIXEL_MEAN = np.array([123.675, 116.28, 103.53], dtype=np.float32)
PIXEL_STD = np.array([58.395, 57.12, 57.375], dtype=np.float32)
DECODER_INPUTS = ("image_embeddings", "point_coords", "point_labels", "mask_input", "has_mask_input", "orig_im_size")
MODEL_DIR_ENV = "PLANTORV_SAM_MODEL_DIR"
EXPECTED = "encoder.onnx + decoder.onnx (or e.g. vit_b_encoder.onnx + vit_b_decoder.onnx / mobile_sam.onnx)"


def find_models(model_dir: Path | None, encoder: str | None = None, decoder: str | None = None) -> tuple[Path, Path]:
    """(encoder, decoder) paths in ``model_dir``; a one-line error naming what is missing."""
    if model_dir is None:
        raise BackendUnavailableError(f"sam-onnx needs --model-dir with {EXPECTED}")
    d = Path(model_dir)
    if not d.is_dir():
        raise BackendUnavailableError(f"sam-onnx model dir {d} does not exist; it must hold {EXPECTED}")
    files = sorted(p for p in d.glob("*.onnx") if p.is_file())

    def pick(explicit: str | None, exact: str, word: str, exclude: set[Path]) -> Path | None:
        if explicit:
            p = d / explicit
            if not p.is_file():
                raise BackendUnavailableError(f"sam-onnx: {p} does not exist")
            return p
        if (d / exact).is_file():
            return d / exact
        hits = [p for p in files if word in p.name.lower() and p not in exclude]
        if len(hits) > 1:
            raise BackendUnavailableError(
                f"sam-onnx: several {word} files in {d} ({', '.join(p.name for p in hits)}); "
                f"rename one to {exact} or pass extra {word}=NAME"
            )
        return hits[0] if hits else None

    enc = pick(encoder, "encoder.onnx", "encoder", set())
    if enc is None:
        raise BackendUnavailableError(f"sam-onnx: no encoder in {d}; expected {EXPECTED}")
    dec = pick(decoder, "decoder.onnx", "decoder", {enc})
    if dec is None:
        rest = [p for p in files if p != enc]
        if len(rest) == 1:
            dec = rest[0]
    if dec is None:
        raise BackendUnavailableError(f"sam-onnx: no decoder in {d}; expected {EXPECTED}")
    return enc, dec


def _session(path: Path) -> Any:
    import onnxruntime as ort

    try:
        return ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    except Exception as exc:  # onnxruntime raises its own exception types for bad files
        raise BackendUnavailableError(
            f"{path} is not a loadable ONNX model ({' '.join(str(exc).split())[:160]})"
        ) from exc


def _dyn(dim: Any) -> bool:
    return not isinstance(dim, int) or dim <= 0


_ORT_DTYPES = {"tensor(float)": np.float32, "tensor(double)": np.float64, "tensor(int64)": np.int64,
               "tensor(int32)": np.int32, "tensor(uint8)": np.uint8, "tensor(float16)": np.float16}


class SamOnnxSegmenter(Backend):
    name: ClassVar[str] = "sam-onnx"
    # Object-level masks: the paper's 0.35 % lower bound (tuned to its camera) drops a 3 cm block, ~0.05 %
    # of a 1080p image at 1 m; 0.02 % keeps it and still drops specks. Percentages scale with resolution.
    default_filters: ClassVar[FilterConfig] = FilterConfig(min_area_pct=0.02)

    def __init__(self, options: BackendOptions | None = None, **fields: Any) -> None:
        o = options_from(options, fields, self.name)
        self.options = o
        n = self.name
        self.points_per_side = extra_int(o, "points_per_side", 32, n)
        self.points_per_batch = extra_int(o, "points_per_batch", 16, n)
        self.pred_iou_thresh = extra_float(o, "pred_iou_thresh", 0.88, n)
        self.stability_thresh = extra_float(o, "stability_score_thresh", 0.95, n)
        self.stability_offset = extra_float(o, "stability_score_offset", 1.0, n)
        self.mask_threshold = extra_float(o, "mask_threshold", 0.0, n)
        self.nms_thresh = extra_float(o, "box_nms_thresh", 0.7, n)
        self.min_region = extra_int(o, "min_mask_region_area", 100, n)
        self.max_side = extra_int(o, "max_side", 1024, n)
        if self.points_per_side < 1 or self.points_per_batch < 1 or self.max_side < 16:
            raise ConfigError(f"{n}: points_per_side and points_per_batch must be ≥ 1 and max_side ≥ 16")
        self._enc: Any = None
        self._dec: Any = None
        self.batched = False

    @classmethod
    def check_available(cls, options: BackendOptions | None = None) -> str | None:
        given = options.model_dir if options is not None else None
        env = str(given) if given else os.environ.get(MODEL_DIR_ENV)
        if not env:
            return f"needs --model-dir with {EXPECTED} (or set {MODEL_DIR_ENV})"
        try:
            find_models(Path(env))
        except BackendUnavailableError as exc:
            return str(exc)
        return None

    def setup(self) -> None:
        if self._enc is not None:
            return
        model_dir = self.options.model_dir or (Path(os.environ[MODEL_DIR_ENV]) if os.environ.get(MODEL_DIR_ENV) else None)
        enc_path, dec_path = find_models(
            model_dir, self.options.extra.get("encoder"), self.options.extra.get("decoder")
        )
        enc, dec = _session(enc_path), _session(dec_path)
        names = {i.name for i in dec.get_inputs()}
        missing = [x for x in DECODER_INPUTS if x not in names]
        if missing:
            raise BackendUnavailableError(
                f"sam-onnx: decoder {dec_path.name} lacks input(s) {', '.join(missing)}; expected the SAM ONNX "
                f"layout ({', '.join(DECODER_INPUTS)})"
            )
        outs = [o.name for o in dec.get_outputs()]
        if len(outs) < 2:
            raise BackendUnavailableError(f"sam-onnx: decoder {dec_path.name} must output masks and iou_predictions")
        self._dec_in = {i.name: i for i in dec.get_inputs()}
        self._dec_out = [o if o in outs else None for o in ("masks", "iou_predictions")]
        self.batched = _dyn(self._dec_in["point_coords"].shape[0])
        inp = enc.get_inputs()[0]
        self._enc_input = inp
        shape = list(inp.shape)
        if len(shape) == 4 and shape[1] == 3:
            self.layout, side = "nchw", shape[2]
        elif len(shape) == 4 and shape[3] == 3:
            self.layout, side = "nhwc", shape[1]
        elif len(shape) == 3 and shape[2] == 3:
            self.layout, side = "hwc", shape[0]
        else:
            raise BackendUnavailableError(
                f"sam-onnx: encoder {enc_path.name} input {inp.name} has shape {shape}; expected (1,3,S,S) or (S,S,3)"
            )
        self.side = 1024 if _dyn(side) else int(side)
        self._enc_dtype = _ORT_DTYPES.get(inp.type, np.float32)
        enc_outs = [o.name for o in enc.get_outputs()]
        self._emb_name = "image_embeddings" if "image_embeddings" in enc_outs else enc_outs[0]
        self._enc, self._dec = enc, dec
        log.info(f"sam-onnx: {enc_path.name} ({self.layout}, {self.side}px) + {dec_path.name} "
                 f"({'batched' if self.batched else 'one prompt per run'})")

    def close(self) -> None:
        self._enc = self._dec = None

    # -- model I/O ----------------------------------------------------------------------------------
    def _encode(self, rgb: np.ndarray) -> tuple[np.ndarray, float]:
        h, w = rgb.shape[:2]
        scale = self.side / float(max(h, w))
        nh, nw = round(h * scale), round(w * scale)
        resized = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_LINEAR)
        if self.layout == "nchw":
            x = (resized.astype(np.float32) - PIXEL_MEAN) / PIXEL_STD
        else:
            x = resized.astype(np.float32)
        padded = np.zeros((self.side, self.side, 3), dtype=np.float32)
        padded[:nh, :nw] = x
        if self.layout == "nchw":
            tensor = padded.transpose(2, 0, 1)[None]
        elif self.layout == "nhwc":
            tensor = padded[None]
        else:
            tensor = padded
        tensor = np.ascontiguousarray(tensor.astype(self._enc_dtype))
        emb = self._enc.run([self._emb_name], {self._enc_input.name: tensor})[0]
        return np.asarray(emb), scale

    def _feed(self, name: str, value: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(value.astype(_ORT_DTYPES.get(self._dec_in[name].type, np.float32)))

    def _decode(self, emb: np.ndarray, points: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
        """Logits (B, K, H, W) and predicted IoU (B, K) for B single-point prompts."""
        b = points.shape[0]
        coords = np.concatenate([points[:, None, :], np.zeros((b, 1, 2))], axis=1)
        labels = np.tile(np.array([[1.0, -1.0]]), (b, 1))
        mshape = self._dec_in["mask_input"].shape
        low = 256 if _dyn(mshape[-1]) else int(mshape[-1])
        mb = b if _dyn(mshape[0]) else 1
        feeds = {
            "image_embeddings": self._feed("image_embeddings", emb),
            "point_coords": self._feed("point_coords", coords),
            "point_labels": self._feed("point_labels", labels),
            "mask_input": self._feed("mask_input", np.zeros((mb, 1, low, low))),
            "has_mask_input": self._feed("has_mask_input", np.zeros(1)),
            "orig_im_size": self._feed("orig_im_size", np.array(size, dtype=np.float64)),
        }
        outs = self._dec.run(self._dec_out, feeds) if all(self._dec_out) else self._dec.run(None, feeds)
        masks, iou = np.asarray(outs[0], dtype=np.float32), np.asarray(outs[1], dtype=np.float32)
        if masks.ndim != 4 or iou.shape[:2] != masks.shape[:2]:
            raise PerceptionError(f"sam-onnx: decoder gave masks {masks.shape} and iou {iou.shape}; expected (B,K,H,W), (B,K)")
        if masks.shape[1] == 4:  # multimask export: token 0 is the single-mask output
            masks, iou = masks[:, 1:], iou[:, 1:]
        return masks, iou

    # -- automatic mask generation ------------------------------------------------------------------
    def segment(self, ctx: FrameContext) -> list[Segment]:
        if self._enc is None:
            self.setup()
        rgb = ctx.rgb
        h, w = rgb.shape[:2]
        s = min(1.0, self.max_side / float(max(h, w)))
        work = rgb if s >= 1.0 else cv2.resize(rgb, (round(w * s), round(h * s)), interpolation=cv2.INTER_AREA)
        wh, ww = work.shape[:2]
        emb, scale = self._encode(work)
        grid = sam_amg.point_grid(self.points_per_side) * np.array([ww, wh], dtype=np.float64)
        step = self.points_per_batch if self.batched else 1
        kept_masks = np.zeros((0, wh, ww), dtype=bool)
        kept_scores = np.zeros(0)
        for start in range(0, len(grid), step):
            pts = grid[start : start + step]
            logits, iou = self._decode(emb, pts * scale, (wh, ww))
            logits = logits.reshape(-1, wh, ww)
            iou = iou.reshape(-1)
            ok = iou > self.pred_iou_thresh
            if not ok.any():
                continue
            logits, iou = logits[ok], iou[ok]
            stab = sam_amg.stability_scores(logits, self.mask_threshold, self.stability_offset)
            ok = stab >= self.stability_thresh
            if not ok.any():
                continue
            masks = logits[ok] > self.mask_threshold
            nonempty = masks.reshape(masks.shape[0], -1).any(axis=1)
            kept_masks = np.concatenate([kept_masks, masks[nonempty]])
            kept_scores = np.concatenate([kept_scores, iou[ok][nonempty]])
            keep = sam_amg.box_nms(sam_amg.mask_boxes(kept_masks), kept_scores, self.nms_thresh)
            kept_masks, kept_scores = kept_masks[keep], kept_scores[keep]
        segments = self._postprocess(kept_masks, kept_scores)
        if (wh, ww) != (h, w):
            segments = [
                Segment(
                    mask=cv2.resize(sg.mask.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool),
                    score=sg.score,
                )
                for sg in segments
            ]
        log.info(f"sam-onnx: {len(grid)} prompts → {len(segments)} masks")
        return segments

    def _postprocess(self, masks: np.ndarray, scores: np.ndarray) -> list[Segment]:
        if masks.shape[0] == 0:
            return []
        if self.min_region <= 0:
            return [Segment(mask=m, score=float(sc)) for m, sc in zip(masks, scores, strict=True)]
        cleaned, unchanged = [], []
        for m in masks:
            c, changed = sam_amg.clean_mask(m, self.min_region)
            cleaned.append(c)
            unchanged.append(0.0 if changed else 1.0)
        arr = np.stack(cleaned)
        nonempty = arr.reshape(arr.shape[0], -1).any(axis=1)
        idx = np.flatnonzero(nonempty)
        if idx.size == 0:
            return []
        # SAM prefers masks that needed no cleaning when cleaned masks now overlap.
        keep = sam_amg.box_nms(sam_amg.mask_boxes(arr[idx]), np.asarray(unchanged)[idx], self.nms_thresh)
        return [Segment(mask=arr[idx[k]], score=float(scores[idx[k]])) for k in keep]
