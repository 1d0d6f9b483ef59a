"""``openai`` and ``anthropic`` annotators: one VLM question per object mask.

Each question carries the full scene (shortest side downscaled to 768 px) and the object's crop (the
mask's box padded 15 %; ``extra["crop"] = "masked"`` greys out pixels outside the mask), in that
order, with the closed label list, and asks for bare JSON ``{tag, description}``. Objects are asked
concurrently (``BackendOptions.concurrency``), each answer is cached on disk as soon as it arrives.

Fallbacks (documented, never a traceback): a tag outside the list → "Unknown object" (after the
one-step normalisation of :func:`~plantorv.perception.vlm.parsing.match_label`); an answer that is
still not the expected JSON after ``parse_attempts`` tries → "Unknown object", confidence 0, with a
warning. Transport failures (unreachable endpoint, timeouts and 5xx past the retries, other 4xx)
are a one-line :class:`~plantorv.errors.EndpointError`: tagging every object "unknown" because the
server is down would hide the problem.
"""

from __future__ import annotations

from typing import Any, ClassVar

from plantorv.logs import get_logger
from plantorv.perception.base import UNKNOWN_TAG, Annotation, BackendOptions, FrameContext, Segment
from plantorv.perception.vlm.client import OwnsVlmClient, VlmClient, VlmConfig, key_problem
from plantorv.perception.vlm.images import downscale_short_side, encode, object_crop
from plantorv.perception.vlm.options import options_from
from plantorv.perception.vlm.parsing import match_label, parse_annotation
from plantorv.perception.vlm.prompts import annotation_prompt

log = get_logger("perception")


class VlmAnnotator(OwnsVlmClient):
    """Shared logic; subclasses fix the provider."""

    name: ClassVar[str] = "vlm"
    provider: ClassVar[str] = "openai"

    def __init__(self, options: BackendOptions | None = None, **fields: Any) -> None:
        self.options = options_from(options, fields, self.name)
        self.config = VlmConfig.from_options(self.options, provider=self.provider)
        self.masked_crop = self.options.extra.get("crop", "box") == "masked"
        self.image_format = self.options.extra.get("image_format", "png")
        self._client: VlmClient | None = None

    @classmethod
    def check_available(cls, options: BackendOptions | None = None) -> str | None:
        """No key is needed for a local endpoint; ``--api-key-env`` names the variable to look at."""
        if options is None:
            return key_problem(cls.provider, None, None)
        return key_problem(cls.provider, options.api_key_env, options.endpoint)

    def _endpoint_label(self) -> str:
        return f"{self.name} annotator endpoint"

    def annotate(self, ctx: FrameContext, segments: list[Segment]) -> list[Annotation]:
        client = self.client
        labels = list(ctx.labels) if ctx.labels is not None else None
        prompt = annotation_prompt(labels)
        scene_small, _ = downscale_short_side(ctx.rgb)
        scene = encode(scene_small, self.image_format)

        def one(seg: Segment) -> Annotation:
            if not seg.mask.any():
                return Annotation(tag=UNKNOWN_TAG, description="empty mask", confidence=0.0)
            crop = encode(object_crop(ctx.rgb, seg.mask, masked=self.masked_crop), self.image_format)
            answer = client.ask(prompt, [scene, crop], parse_annotation, labels=labels, purpose="annotation")
            if answer is None:
                log.warning(f"{self.name}: no usable answer for an object; tagged {UNKNOWN_TAG!r}")
                return Annotation(tag=UNKNOWN_TAG, description="", confidence=0.0)
            tag = match_label(str(answer["tag"]), labels)
            if tag == UNKNOWN_TAG and answer["tag"].strip() and labels is not None:
                log.info(f"{self.name}: tag {answer['tag']!r} is not in the label list; using {UNKNOWN_TAG!r}")
            return Annotation(
                tag=tag,
                description=str(answer.get("description", "")),
                confidence=1.0 if tag != UNKNOWN_TAG else 0.5,
            )

        return client.map(one, segments)


class OpenAIAnnotator(VlmAnnotator):
    """Any OpenAI-compatible chat-completions endpoint (OpenAI, Azure OpenAI, vLLM, Ollama)."""

    name = "openai"
    provider = "openai"


class AnthropicAnnotator(VlmAnnotator):
    """The Anthropic Messages API."""

    name = "anthropic"
    provider = "anthropic"
