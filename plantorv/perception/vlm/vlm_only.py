"""``vlm-only``: the paper's Table I baseline — one VLM call replaces segmentation, tags and depth.

The frame is downscaled so its shortest side is 768 px (§8.2), the model returns tags, boxes
[x, y, w, h] in that image and ``depth_mm``; boxes are mapped back to the colour image. Parsing is
tolerant (§8.3, :func:`~plantorv.perception.vlm.parsing.parse_detections`). Provider: ``openai``
(default) or ``anthropic`` via ``extra["provider"]``; endpoint, model and key as for the annotators.

Pipeline hook: this class has ``replaces_segmentation = True`` and ``perceive_frame(ctx)``, which
returns finished :class:`~plantorv.model.scene.SceneObject` records (``depth_method="vlm"``, or
``"none"`` when the model gave no usable depth; the camera position is the box centre deprojected at
that depth). The pipeline skips its segmenter, filters, annotator and grounding for it.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from plantorv.errors import PerceptionError
from plantorv.logs import get_logger
from plantorv.model.scene import SceneObject
from plantorv.perception.base import BackendOptions, FrameContext, Segment
from plantorv.perception.vlm.client import OwnsVlmClient, VlmClient, VlmConfig, key_problem
from plantorv.perception.vlm.images import downscale_short_side, encode
from plantorv.perception.vlm.options import options_from
from plantorv.perception.vlm.parsing import Detection, detections_from_json, match_label, parse_detections
from plantorv.perception.vlm.prompts import vlm_only_prompt

log = get_logger("perception")


class VlmOnlyAnnotator(OwnsVlmClient):
    name: ClassVar[str] = "vlm-only"
    replaces_segmentation: ClassVar[bool] = True

    def __init__(self, options: BackendOptions | None = None, **fields: Any) -> None:
        self.options = options_from(options, fields, self.name)
        self.config = VlmConfig.from_options(self.options)
        self.image_format = self.options.extra.get("image_format", "png")
        self._client: VlmClient | None = None

    @classmethod
    def check_available(cls, options: BackendOptions | None = None) -> str | None:
        # The provider the options name, else either: ready when it has its key (or a local endpoint is given).
        if options is not None and options.extra.get("provider") in ("openai", "anthropic"):
            return key_problem(options.extra["provider"], options.api_key_env, options.endpoint)
        env, url = (options.api_key_env, options.endpoint) if options is not None else (None, None)
        reasons = [key_problem(p, env, url) for p in ("openai", "anthropic")]
        return None if any(r is None for r in reasons) else reasons[0]

    def _endpoint_label(self) -> str:
        return f"vlm-only {self.config.provider} endpoint"

    def annotate(self, ctx: FrameContext, segments: list[Segment]) -> list[Any]:
        raise PerceptionError("the vlm-only annotator replaces segmentation; the pipeline must call perceive_frame()")

    def detect(self, ctx: FrameContext) -> list[Detection]:
        """Detections in colour-image pixels (boxes mapped back from the downscaled image)."""
        client = self.client
        small, scale = downscale_short_side(ctx.rgb)
        sh, sw = small.shape[:2]
        labels = list(ctx.labels) if ctx.labels is not None else None
        prompt = vlm_only_prompt(labels, sw, sh)

        def parse(text: str | None) -> list[dict[str, Any]] | None:
            return parse_detections(text, sw, sh)

        answer = client.ask(prompt, [encode(small, self.image_format)], parse, labels=labels, purpose="vlm-only")
        if answer is None:
            log.warning("vlm-only: no usable answer for the frame; no objects")
            return []
        h, w = ctx.shape
        out: list[Detection] = []
        for d in detections_from_json(answer):
            x, y, bw, bh = (v / scale for v in d.bbox)
            x0, y0 = min(max(x, 0.0), w), min(max(y, 0.0), h)
            x1, y1 = min(max(x + bw, 0.0), w), min(max(y + bh, 0.0), h)
            out.append(Detection(match_label(d.tag, labels), d.description, (x0, y0, x1 - x0, y1 - y0), d.depth_mm))
        return out

    def perceive_frame(self, ctx: FrameContext) -> list[SceneObject]:
        rig = ctx.frame.rig
        objects: list[SceneObject] = []
        for i, d in enumerate(self.detect(ctx)):
            x, y, bw, bh = d.bbox
            bbox = (int(np.floor(x)), int(np.floor(y)), max(1, round(bw)), max(1, round(bh)))
            cx, cy = x + bw / 2.0, y + bh / 2.0
            pos_cam: tuple[float, float, float] | None = None
            pos_base: tuple[float, float, float] | None = None
            if d.depth_mm is not None:
                p = rig.color.deproject(np.array([[cx, cy]]), d.depth_mm / 1000.0)[0]
                pos_cam = (float(p[0]), float(p[1]), float(p[2]))
                if rig.T_base_camera is not None:
                    b = rig.T_base_camera.apply(p[None, :])[0]
                    pos_base = (float(b[0]), float(b[1]), float(b[2]))
            objects.append(
                SceneObject(
                    id=f"obj_{i + 1}",
                    tag=d.tag,
                    description=d.description,
                    bbox=bbox,
                    centroid_px=(cx, cy),
                    depth_mm=d.depth_mm,
                    depth_method="vlm" if d.depth_mm is not None else "none",
                    position_camera_m=pos_cam,
                    position_base_m=pos_base,
                    confidence=0.5,
                )
            )
        return objects
