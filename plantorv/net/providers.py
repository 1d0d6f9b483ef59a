"""The two wire protocols a VLM or LLM is reached by: OpenAI chat completions and Anthropic messages.

A provider only knows how to turn a request into a body and a response back into text: (prompt, images)
for perception's VLM calls, (system, messages, JSON schema) for knowledge's structured goal answers.
Transport and retries live in :mod:`plantorv.net.http`; caching in perception's VLM client. Perception and
knowledge both speak through this one module.

``openai``: ``POST {endpoint}/chat/completions`` (default endpoint ``https://api.openai.com/v1``, key in
``$OPENAI_API_KEY`` as ``Authorization: Bearer``). One user message whose content is the text part
followed by the images as ``image_url`` data URLs, in the order given. Works with vLLM and Ollama
(``http://localhost:11434/v1``). **Azure OpenAI**: pass the deployment URL as the endpoint
(``https://NAME.openai.azure.com/openai/deployments/DEPLOYMENT``) and ``extra["api_version"]``; the key
is then sent as the ``api-key`` header and ``api-version`` as a query parameter.

``anthropic``: ``POST {endpoint}/v1/messages`` (default ``https://api.anthropic.com``, key in
``$ANTHROPIC_API_KEY`` as ``x-api-key``, ``anthropic-version: 2023-06-01``). Content blocks: the
images (base64 source) in order, then the text.

Optional request knobs from ``BackendOptions.extra``: ``max_tokens`` (openai sends it as
``max_completion_tokens``, which current OpenAI models and vLLM accept; anthropic requires it, default
1024), ``temperature``, ``seed`` (openai only).
"""

from __future__ import annotations

import base64
import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

ANTHROPIC_VERSION = "2023-06-01"


@dataclass(frozen=True, slots=True)
class EncodedImage:
    data: bytes
    media_type: str  # image/png or image/jpeg

    def b64(self) -> str:
        return base64.b64encode(self.data).decode("ascii")


@dataclass(frozen=True, slots=True)
class ProviderSpec:
    name: str
    default_endpoint: str
    default_model: str
    default_key_env: str


PROVIDERS: dict[str, ProviderSpec] = {
    "openai": ProviderSpec("openai", "https://api.openai.com/v1", "gpt-4o", "OPENAI_API_KEY"),
    "anthropic": ProviderSpec("anthropic", "https://api.anthropic.com", "claude-sonnet-4-5", "ANTHROPIC_API_KEY"),
}


class Provider:
    """Base: subclasses build the request and read the answer text."""

    spec: ProviderSpec

    def __init__(self, model: str, extra: Mapping[str, str]) -> None:
        self.model = model
        self.extra = dict(extra)

    @property
    def name(self) -> str:
        return self.spec.name

    def path(self, base_url: str) -> str:
        raise NotImplementedError

    def auth(self, api_key: str | None) -> tuple[dict[str, str], dict[str, str]]:
        """(headers, query params) for this key."""
        raise NotImplementedError

    def body(self, prompt: str, images: list[EncodedImage]) -> dict[str, Any]:
        raise NotImplementedError

    def answer_text(self, response: Any) -> str | None:
        """The model's text, or None when the response has none (empty choices, refusal)."""
        raise NotImplementedError

    def chat_body(self, system: str, messages: list[dict[str, Any]], schema: dict[str, Any],
                  schema_name: str) -> dict[str, Any]:
        """A text conversation whose answer must follow ``schema`` (structured output)."""
        raise NotImplementedError

    def structured_text(self, response: Any) -> str | None:
        """The structured answer as JSON text (None: the response has none)."""
        return self.answer_text(response)

    def cache_knobs(self) -> dict[str, str]:
        """Request options that change the answer, hence belong to the cache key."""
        return {k: v for k, v in sorted(self.extra.items()) if k in ("max_tokens", "temperature", "seed")}


class OpenAIProvider(Provider):
    spec = PROVIDERS["openai"]

    @property
    def azure(self) -> bool:
        return bool(self.extra.get("api_version"))

    def path(self, base_url: str) -> str:
        return "/chat/completions"

    def auth(self, api_key: str | None) -> tuple[dict[str, str], dict[str, str]]:
        headers: dict[str, str] = {}
        params: dict[str, str] = {}
        if self.azure:
            params["api-version"] = self.extra["api_version"]
            if api_key:
                headers["api-key"] = api_key
        elif api_key:
            headers["Authorization"] = f"Bearer {api_key}"
        return headers, params

    def body(self, prompt: str, images: list[EncodedImage]) -> dict[str, Any]:
        content: list[dict[str, Any]] = [{"type": "text", "text": prompt}]
        for im in images:
            content.append({"type": "image_url", "image_url": {"url": f"data:{im.media_type};base64,{im.b64()}"}})
        body: dict[str, Any] = {"model": self.model, "messages": [{"role": "user", "content": content}]}
        if "max_tokens" in self.extra:
            body["max_completion_tokens"] = int(self.extra["max_tokens"])
        if "temperature" in self.extra:
            body["temperature"] = float(self.extra["temperature"])
        if "seed" in self.extra:
            body["seed"] = int(self.extra["seed"])
        return body

    def chat_body(self, system: str, messages: list[dict[str, Any]], schema: dict[str, Any],
                  schema_name: str) -> dict[str, Any]:
        return {
            "model": self.model, "temperature": 0,
            "messages": [{"role": "system", "content": system}, *messages],
            "response_format": {"type": "json_schema", "json_schema": {"name": schema_name, "strict": True, "schema": schema}},
        }

    def answer_text(self, response: Any) -> str | None:
        if not isinstance(response, dict):
            return None
        choices = response.get("choices")
        if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
            return None
        message = choices[0].get("message")
        if not isinstance(message, dict):
            return None
        content = message.get("content")
        if isinstance(content, str):
            return content
        if isinstance(content, list):  # some servers return content parts
            parts = [p.get("text", "") for p in content if isinstance(p, dict)]
            return "".join(str(p) for p in parts) or None
        return None


class AnthropicProvider(Provider):
    spec = PROVIDERS["anthropic"]

    def path(self, base_url: str) -> str:
        # Accept both https://api.anthropic.com and https://api.anthropic.com/v1 as the endpoint.
        return "/messages" if base_url.rstrip("/").endswith("/v1") else "/v1/messages"

    def auth(self, api_key: str | None) -> tuple[dict[str, str], dict[str, str]]:
        headers = {"anthropic-version": ANTHROPIC_VERSION}
        if api_key:
            headers["x-api-key"] = api_key
        return headers, {}

    def body(self, prompt: str, images: list[EncodedImage]) -> dict[str, Any]:
        content: list[dict[str, Any]] = [
            {"type": "image", "source": {"type": "base64", "media_type": im.media_type, "data": im.b64()}}
            for im in images
        ]
        content.append({"type": "text", "text": prompt})
        body: dict[str, Any] = {
            "model": self.model,
            "max_tokens": int(self.extra.get("max_tokens", "1024")),
            "messages": [{"role": "user", "content": content}],
        }
        if "temperature" in self.extra:
            body["temperature"] = float(self.extra["temperature"])
        return body

    def chat_body(self, system: str, messages: list[dict[str, Any]], schema: dict[str, Any],
                  schema_name: str) -> dict[str, Any]:
        # Anthropic's structured output: one forced tool whose input is the answer.
        return {
            "model": self.model, "max_tokens": int(self.extra.get("max_tokens", "1024")), "system": system,
            "messages": messages,
            "tools": [{"name": schema_name, "description": "Give the answer.", "input_schema": schema}],
            "tool_choice": {"type": "tool", "name": schema_name},
        }

    def structured_text(self, response: Any) -> str | None:
        if isinstance(response, dict) and isinstance(response.get("content"), list):
            for block in response["content"]:
                if isinstance(block, dict) and block.get("type") == "tool_use":
                    return json.dumps(block.get("input"))
        return self.answer_text(response)

    def answer_text(self, response: Any) -> str | None:
        if not isinstance(response, dict):
            return None
        blocks = response.get("content")
        if not isinstance(blocks, list):
            return None
        texts = [str(b.get("text", "")) for b in blocks if isinstance(b, dict) and b.get("type") == "text"]
        return "".join(texts) or None


PROVIDER_CLASSES: dict[str, type[Provider]] = {"openai": OpenAIProvider, "anthropic": AnthropicProvider}
