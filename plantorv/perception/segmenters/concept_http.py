"""``concept-http``: VLM scene inventory → text-promptable segmentation server (the paper's best setup).

Stage 1 asks a VLM for the scene inventory (§3.3 rules: whole objects, specific by colour/size/shape,
no position/count/relation, no table/walls/floor) as ``{"objects": [...], "task_relevant": [...]}``.
Stage 2 sends the phrases and the image to a segmentation server (e.g. SAM 3 behind a small wrapper).
Each mask keeps its phrase as ``label_hint``; masks of the same phrase that come within ``MERGE_GAP``
(5 px) of each other are merged (rebuilds towers of bricks).

HTTP contract of the segmentation server (JSON over HTTP, version 1)
--------------------------------------------------------------------
``GET {endpoint}/health`` → 200 with any JSON object, e.g. ``{"status": "ok"}``. Called in ``setup()``.

``POST {endpoint}/segment`` with::

    {"image": "<base64 PNG, RGB>", "prompts": ["red cube", ...], "threshold": 0.25}

answers 200 with::

    {"masks": [{"prompt": "red cube", "score": 0.91,
                "rle": {"size": [height, width], "counts": [z0, o1, z1, o2, ...]}}, ...]}

``rle`` is plantorv's run-length encoding (:class:`~plantorv.model.mask.RLEMask`): runs over the mask in
row-major order, starting with a (possibly empty) run of zeros, alternating; the runs add up to
height × width. Masks may come at another size than the image sent; they are resized (nearest) to the
colour image. ``score`` is optional (default 1), ``prompt`` must be one of the prompts sent. Errors:
any non-2xx; 429/5xx are retried like every plantorv HTTP call.

Options. Segmentation server URL: ``extra["seg_endpoint"]``, else ``$PLANTORV_SEG_ENDPOINT``, else
``endpoint``. Inventory VLM: ``extra`` keys with a ``vlm_`` prefix (``vlm_provider``, ``vlm_endpoint``,
``vlm_model``, ``vlm_api_key_env``; see :mod:`plantorv.perception.vlm.client`); when the server URL
did not come from ``endpoint``, missing ones fall back to ``endpoint`` / ``model`` / ``api_key_env``
(and ``extra["provider"]``), so ``--segmenter concept-http --annotator openai --endpoint VLM
--option seg_endpoint=SEG`` uses one VLM for both stages. Also ``extra``: ``threshold`` (default
0.25), ``concepts`` (``;``-separated phrases that replace the VLM inventory, as the reference's fixed
``concepts`` list), ``task`` (fills ``task_relevant``).
"""

from __future__ import annotations

import base64
import os
from typing import Any, ClassVar

import cv2
import numpy as np

from plantorv.backend import Backend
from plantorv.errors import BackendUnavailableError, EndpointError, PerceptionError, PlantorvError
from plantorv.logs import get_logger
from plantorv.model.mask import RLEMask
from plantorv.net.http import HttpJsonClient
from plantorv.perception.base import BackendOptions, FrameContext, Segment
from plantorv.perception.filters import FilterConfig
from plantorv.perception.vlm.client import VlmClient, VlmConfig, key_problem
from plantorv.perception.vlm.images import downscale_short_side, encode
from plantorv.perception.vlm.options import extra_float, options_from
from plantorv.perception.vlm.parsing import clean_phrases, parse_inventory
from plantorv.perception.vlm.prompts import inventory_prompt

log = get_logger("perception")

MERGE_GAP = 5  # px: same-concept masks this close are one object
SEG_ENDPOINT_ENV = "PLANTORV_SEG_ENDPOINT"


def merge_same_concept(segments: list[Segment], gap: int = MERGE_GAP) -> list[Segment]:
    """Union masks with the same ``label_hint`` separated by at most ``gap`` background px (transitively)."""
    if len(segments) < 2:
        return list(segments)
    parent = list(range(len(segments)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    reach = gap + 1  # pixel-centre distance across ``gap`` empty pixels
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * reach + 1, 2 * reach + 1))
    grown = [cv2.dilate(s.mask.astype(np.uint8), kernel).astype(bool) for s in segments]
    for i in range(len(segments)):
        for j in range(i + 1, len(segments)):
            if segments[i].label_hint != segments[j].label_hint:
                continue
            if np.logical_and(grown[i], segments[j].mask).any():
                parent[find(j)] = find(i)
    groups: dict[int, list[int]] = {}
    for i in range(len(segments)):
        groups.setdefault(find(i), []).append(i)
    out: list[Segment] = []
    for members in groups.values():
        mask = np.logical_or.reduce([segments[m].mask for m in members])
        first = segments[members[0]]
        out.append(Segment(mask=mask, score=max(segments[m].score for m in members),
                           label_hint=first.label_hint, kind_hint=first.kind_hint))
    return out


def decode_masks(answer: Any, prompts: list[str], shape: tuple[int, int], what: str) -> list[Segment]:
    """The server's ``masks`` as Segments at ``shape``; a reply off the contract is a one-line error."""
    if not isinstance(answer, dict) or not isinstance(answer.get("masks"), list):
        raise PerceptionError(f"{what} answered without a 'masks' list; see the concept-http contract")
    h, w = shape
    known = set(prompts)
    out: list[Segment] = []
    for i, m in enumerate(answer["masks"]):
        try:
            rle = RLEMask.model_validate(m["rle"])
            prompt = str(m.get("prompt", ""))
            score = float(m.get("score", 1.0))
        except (KeyError, TypeError, ValueError) as exc:
            raise PerceptionError(f"{what}: mask {i} is not {{prompt, score, rle:{{size, counts}}}}: "
                                  f"{' '.join(str(exc).split())[:160]}") from None
        if prompt not in known:
            log.warning(f"{what}: mask {i} names prompt {prompt!r}, which was not sent; kept without a hint")
        mask = rle.decode()
        if mask.shape != (h, w):
            mask = cv2.resize(mask.astype(np.uint8), (w, h), interpolation=cv2.INTER_NEAREST).astype(bool)
        if mask.any():
            out.append(Segment(mask=mask, score=score, label_hint=prompt if prompt in known else None))
    return out


class ConceptHttpSegmenter(Backend):
    name: ClassVar[str] = "concept-http"
    # Object-level masks: the paper's 0.35 % lower bound (tuned to its camera) drops a 3 cm block, ~0.05 %
    # of a 1080p image at 1 m; 0.02 % keeps it and still drops specks. Percentages scale with resolution.
    default_filters: ClassVar[FilterConfig] = FilterConfig(min_area_pct=0.02)

    def __init__(self, options: BackendOptions | None = None, **fields: Any) -> None:
        self.options = options_from(options, fields, self.name)
        ex = self.options.extra
        self.threshold = extra_float(self.options, "threshold", 0.25, self.name)
        fixed = ex.get("concepts")
        self.concepts = clean_phrases(fixed.split(";")) if fixed else None
        self.task = ex.get("task") or None
        # The segmentation server: extra seg_endpoint › $PLANTORV_SEG_ENDPOINT › endpoint. When it does
        # not take ``endpoint``, the inventory VLM shares endpoint/model/api_key_env with the annotator.
        explicit = ex.get("seg_endpoint") or os.environ.get(SEG_ENDPOINT_ENV)
        self.seg_endpoint = explicit or self.options.endpoint
        self.vlm_config = VlmConfig.from_options(self.options, prefix="vlm_", shared=bool(explicit))
        self._vlm: VlmClient | None = None
        self._seg: HttpJsonClient | None = None

    @classmethod
    def check_available(cls, options: BackendOptions | None = None) -> str | None:
        """A segmentation server URL, and a key for the inventory VLM unless the concepts are given or it is local."""
        if options is None:
            if not os.environ.get(SEG_ENDPOINT_ENV):
                return f"needs a segmentation server: pass --endpoint URL or option seg_endpoint (or set {SEG_ENDPOINT_ENV})"
            return key_problem("openai", None, None)
        try:
            probe = cls(options)  # construct ≠ connect: only reads the options
        except PlantorvError as exc:
            return exc.one_line()
        if not probe.seg_endpoint:
            return f"needs a segmentation server: pass --endpoint URL or option seg_endpoint (or set {SEG_ENDPOINT_ENV})"
        if probe.concepts is not None:
            return None
        cfg = probe.vlm_config
        return key_problem(cfg.provider, cfg.api_key_env, cfg.endpoint)

    def setup(self) -> None:
        if self._seg is not None:
            return
        if not self.seg_endpoint:
            raise BackendUnavailableError(
                f"concept-http needs a segmentation server URL: pass --endpoint (or set {SEG_ENDPOINT_ENV})"
            )
        if self.concepts is None:
            vlm = VlmClient(self.vlm_config, what=f"concept-http inventory ({self.vlm_config.provider}) endpoint")
            vlm.setup()
            self._vlm = vlm
        seg = HttpJsonClient(
            base_url=self.seg_endpoint,
            what="segmentation server",
            timeout_s=self.options.timeout_s,
            retry=self.vlm_config.retry,
            hint="check --endpoint and that the segmentation server is running",
        )
        seg.setup()
        try:
            seg.get_json("/health")
        except EndpointError:
            seg.close()
            self.close()
            raise
        self._seg = seg

    def close(self) -> None:
        if self._vlm is not None:
            self._vlm.close()
            self._vlm = None
        if self._seg is not None:
            self._seg.close()
            self._seg = None

    def inventory(self, ctx: FrameContext) -> list[str]:
        """The concept phrases for this frame (fixed list, or the VLM's ``objects``)."""
        if self.concepts is not None:
            return list(self.concepts)
        if self._vlm is None:
            self.setup()
        assert self._vlm is not None
        small, _ = downscale_short_side(ctx.rgb)
        answer = self._vlm.ask(inventory_prompt(self.task), [encode(small)], parse_inventory, purpose="inventory")
        if answer is None:
            raise PerceptionError(
                "concept-http: the VLM gave no usable scene inventory (not JSON with an 'objects' list); "
                "retry, use another model, or pass fixed concepts"
            )
        return list(answer["objects"])

    def segment(self, ctx: FrameContext) -> list[Segment]:
        if self._seg is None:
            self.setup()
        assert self._seg is not None
        prompts = self.inventory(ctx)
        if not prompts:
            log.warning("concept-http: the inventory is empty; no objects")
            return []
        image = base64.b64encode(encode(ctx.rgb).data).decode("ascii")
        answer = self._seg.post_json("/segment", {"image": image, "prompts": prompts, "threshold": self.threshold})
        segments = decode_masks(answer, prompts, ctx.shape, "segmentation server")
        merged = merge_same_concept(segments)
        log.info(f"concept-http: {len(prompts)} concepts → {len(segments)} masks → {len(merged)} after merging")
        return merged
