"""A VLM as a function: (prompt, images) → parsed JSON answer, with cache, retries and a thread pool.

Options (from :class:`~plantorv.perception.base.BackendOptions`): ``endpoint``, ``model``,
``api_key_env``, ``timeout_s``, ``max_retries``, ``concurrency``, ``cache_dir``; ``extra`` keys:
``provider`` (openai|anthropic), ``cache`` ("off" disables it), ``parse_attempts`` (how many times an
answer that does not parse is asked again, default 2), ``backoff_s`` / ``backoff_max_s`` /
``retry_after_cap_s`` (retry timing), plus the provider knobs of :mod:`.providers`. A backend that
needs a second VLM (``concept-http``) reads the same keys with a ``vlm_`` prefix from ``extra``.

API key: ``api_key_env`` names the environment variable; ``none`` means the server needs no key.
When unset, the provider's usual variable is used if present; it is required only for the provider's
public endpoint (a local vLLM/Ollama endpoint needs none). The key is never logged, cached or shown.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from plantorv.backend import Backend
from plantorv.errors import BackendUnavailableError, ConfigError
from plantorv.logs import get_logger
from plantorv.net.http import HttpJsonClient, RetryPolicy, redact
from plantorv.net.providers import PROVIDER_CLASSES, PROVIDERS, EncodedImage, Provider
from plantorv.perception.base import BackendOptions
from plantorv.perception.vlm.cache import AnswerCache, cache_key, default_cache_dir

log = get_logger("perception")

T = TypeVar("T")
R = TypeVar("R")
Parser = Callable[[str | None], Any | None]

NO_KEY = ("none", "")


def _float(extra: Mapping[str, str], key: str, default: float) -> float:
    if key not in extra:
        return default
    try:
        return float(extra[key])
    except ValueError:
        raise ConfigError(f"must be a number, got {extra[key]!r}", field=key) from None


@dataclass(frozen=True, slots=True)
class VlmConfig:
    provider: str
    endpoint: str
    model: str
    api_key_env: str | None
    timeout_s: float = 60.0
    retry: RetryPolicy = field(default_factory=RetryPolicy)
    concurrency: int = 4
    cache_dir: Path | None = None
    cache_enabled: bool = True
    parse_attempts: int = 2
    extra: Mapping[str, str] = field(default_factory=dict)

    @classmethod
    def from_options(
        cls, options: BackendOptions, *, provider: str | None = None, prefix: str = "", shared: bool = False
    ) -> VlmConfig:
        """Read the VLM settings; ``prefix`` selects ``extra`` keys (e.g. ``vlm_endpoint``) for a second VLM.

        With a prefix and ``shared=True``, a setting missing under the prefix falls back to the plain
        ``endpoint`` / ``model`` / ``api_key_env`` options (the VLM the annotator uses too).
        """
        raw = options.extra
        ex = {k[len(prefix) :]: v for k, v in raw.items() if k.startswith(prefix)} if prefix else dict(raw)
        if prefix and shared:
            for k, v in (("endpoint", options.endpoint), ("model", options.model), ("api_key_env", options.api_key_env)):
                if k not in ex and v is not None:
                    ex[k] = v
            if "provider" not in ex and "provider" in raw:
                ex["provider"] = raw["provider"]
        name = provider or ex.get("provider") or "openai"
        if name not in PROVIDERS:
            raise ConfigError(f"unknown VLM provider {name!r}; choose one of: {', '.join(PROVIDERS)}",
                              field=f"{prefix}provider")
        spec = PROVIDERS[name]
        endpoint = ex.get("endpoint") if prefix else options.endpoint
        model = ex.get("model") if prefix else options.model
        key_env = ex.get("api_key_env") if prefix else options.api_key_env
        retry = RetryPolicy(
            max_retries=int(_float(raw, "max_retries", options.max_retries)),
            backoff_base_s=_float(raw, "backoff_s", 0.5),
            backoff_max_s=_float(raw, "backoff_max_s", 20.0),
            retry_after_cap_s=_float(raw, "retry_after_cap_s", 60.0),
        )
        return cls(
            provider=name,
            endpoint=(endpoint or spec.default_endpoint).rstrip("/"),
            model=model or spec.default_model,
            api_key_env=key_env,
            timeout_s=options.timeout_s,
            retry=retry,
            concurrency=max(1, options.concurrency),
            cache_dir=options.cache_dir,
            cache_enabled=ex.get("cache", raw.get("cache", "on")).lower() not in ("off", "0", "false", "no"),
            parse_attempts=max(1, int(_float(ex if "parse_attempts" in ex else raw, "parse_attempts", 2))),
            extra={k: v for k, v in ex.items() if k in ("api_version", "max_tokens", "temperature", "seed")},
        )


def key_problem(provider: str, api_key_env: str | None, endpoint: str | None) -> str | None:
    """Why no usable API key is configured, or None (a key is there, or none is needed)."""
    spec = PROVIDERS[provider]
    if api_key_env is not None:
        if api_key_env.lower() in NO_KEY or os.environ.get(api_key_env):
            return None
        return f"environment variable {api_key_env} (the API key) is not set; export it or pass --api-key-env none"
    public = endpoint is None or endpoint.rstrip("/") == spec.default_endpoint
    if public and not os.environ.get(spec.default_key_env):
        return (f"{spec.default_key_env} is not set (needed for {spec.default_endpoint}); export it, "
                "or point --endpoint at a local OpenAI/Anthropic-compatible server")
    return None


class VlmClient:
    """Construct with a config; ``setup()`` reads the key and opens the connection pool."""

    def __init__(self, config: VlmConfig, *, what: str | None = None) -> None:
        self.config = config
        self.what = what or f"{config.provider} endpoint"
        self.provider: Provider = PROVIDER_CLASSES[config.provider](config.model, config.extra)
        self.cache = AnswerCache(default_cache_dir(config.cache_dir), enabled=config.cache_enabled)
        self._http: HttpJsonClient | None = None

    @property
    def requests_sent(self) -> int:
        return self._http.requests_sent if self._http is not None else 0

    def setup(self) -> None:
        c = self.config
        problem = key_problem(c.provider, c.api_key_env, c.endpoint)
        if problem is not None:
            raise BackendUnavailableError(f"{self.what}: {problem}")
        env = c.api_key_env if c.api_key_env is not None else PROVIDERS[c.provider].default_key_env
        key = None if env.lower() in NO_KEY else os.environ.get(env) or None
        headers, params = self.provider.auth(key)
        self._http = HttpJsonClient(
            base_url=c.endpoint,
            what=self.what,
            headers=headers,
            params=params,
            timeout_s=c.timeout_s,
            retry=c.retry,
            secrets=(key,) if key else (),
            hint="check --endpoint and that the VLM server is running",
        )
        self._http.setup()

    def close(self) -> None:
        if self._http is not None:
            self._http.close()
            self._http = None

    def ask(
        self,
        prompt: str,
        images: Sequence[EncodedImage],
        parse: Parser,
        *,
        labels: Sequence[str] | None = None,
        purpose: str = "answer",
    ) -> Any | None:
        """The parsed answer (cached), or None when the model never gave a parseable one."""
        if self._http is None:
            raise BackendUnavailableError(f"{self.what}: used before setup(); call setup() first")
        key = cache_key(
            provider=self.provider.name,
            model=self.config.model,
            prompt=prompt,
            images=[im.data for im in images],
            labels=labels,
            extra={"purpose": purpose, **self.provider.cache_knobs()},
        )
        cached = self.cache.get(key)
        if cached is not None:
            return cached
        body = self.provider.body(prompt, list(images))
        path = self.provider.path(self.config.endpoint)
        for attempt in range(self.config.parse_attempts):
            response = self._http.post_json(path, body)
            text = self.provider.answer_text(response)
            parsed = parse(text)
            if parsed is not None:
                self.cache.put(key, parsed, provider=self.provider.name, model=self.config.model)
                return parsed
            excerpt = redact(repr((text or "")[:120]), self._http.secrets)
            log.warning(f"{self.what}: {purpose} {attempt + 1}/{self.config.parse_attempts} is not the "
                        f"expected JSON ({excerpt})")
        return None

    def _progress(self, done: int, total: int, t0: float) -> None:
        """One line per answer of a batch (``-v``): a frame of 30 objects is 30 calls of seconds each."""
        if total > 1:
            took = time.perf_counter() - t0
            log.info("%s: %d/%d answers in %.1f s, about %.0f s left", self.config.model, done, total, took,
                     took / done * (total - done))

    def map(self, fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
        """``fn`` over ``items`` with at most ``concurrency`` in flight; results in input order.

        Every finished call has already been cached when a later one raises, so a rerun resumes.
        """
        seq = list(items)
        t0 = time.perf_counter()
        if self.config.concurrency <= 1 or len(seq) <= 1:
            out = []
            for k, x in enumerate(seq):
                out.append(fn(x))
                self._progress(k + 1, len(seq), t0)
            return out
        pool = ThreadPoolExecutor(max_workers=self.config.concurrency, thread_name_prefix="plantorv-vlm")
        try:
            futures = [pool.submit(fn, x) for x in seq]
            for k, f in enumerate(as_completed(futures)):
                f.result()  # the first failure stops the batch
                self._progress(k + 1, len(seq), t0)
            return [f.result() for f in futures]
        finally:
            # On a failure, drop the queued calls (in-flight ones finish and are cached).
            pool.shutdown(wait=True, cancel_futures=True)


class OwnsVlmClient(Backend):
    """Construct ≠ connect for a backend that talks to one VLM endpoint: the client is opened by
    ``setup()`` (or on first use through :attr:`client`) and released by ``close()``."""

    config: VlmConfig
    _client: VlmClient | None = None

    def _endpoint_label(self) -> str:
        """How errors name the endpoint (e.g. "openai annotator endpoint")."""
        raise NotImplementedError

    @property
    def client(self) -> VlmClient:
        if self._client is None:
            self.setup()
        assert self._client is not None
        return self._client

    def setup(self) -> None:
        if self._client is None:
            client = VlmClient(self.config, what=self._endpoint_label())
            client.setup()
            self._client = client

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
