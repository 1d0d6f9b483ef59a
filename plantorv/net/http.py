"""JSON over HTTP with retries: the one place plantorv's backends talk to a network service.

Used by perception (VLM annotators, the segmentation server) and knowledge (the ``llm`` goal
parser); it lives outside both so knowledge does not depend on perception's internals.

Design: a **synchronous** ``httpx.Client`` (thread-safe, one connection pool) shared by a small
thread pool in the callers (``VlmClient.map`` in :mod:`plantorv.perception.vlm.client`). Sync +
threads was chosen over asyncio because the pipeline is synchronous and a handful of concurrent
requests per frame does not need an event loop; it also keeps tests simple (plain
``ThreadingHTTPServer``).

Retry policy (:class:`RetryPolicy`): timeouts, connection errors, 408, 429 and 5xx are retried with
exponential backoff and jitter (uniform in [ceiling/2, ceiling]); a 429/503/529 ``Retry-After``
(seconds or HTTP-date) is honoured, capped at ``retry_after_cap_s``. Any
other 4xx fails at once (the request itself is wrong).

Secrets: API keys are passed in as header values and listed in ``secrets``; every message that
leaves this module (exceptions, log lines) goes through :func:`redact`, so a server echoing the key
cannot leak it.
"""

from __future__ import annotations

import email.utils
import random
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import httpx

from plantorv.errors import EndpointError
from plantorv.logs import get_logger

log = get_logger("net")


def retryable(status: int) -> bool:
    """429, 408 and every 5xx (including Anthropic's 529 "overloaded") are worth another try."""
    return status in (408, 429) or status >= 500


@dataclass(frozen=True, slots=True)
class RetryPolicy:
    """How often and how long to wait. ``max_retries`` counts retries after the first attempt."""

    max_retries: int = 4
    backoff_base_s: float = 0.5
    backoff_max_s: float = 20.0
    retry_after_cap_s: float = 60.0

    def delay(self, retry: int, rng: random.Random) -> float:
        """Jittered exponential backoff for the ``retry``-th retry (0-based)."""
        ceiling = min(self.backoff_max_s, self.backoff_base_s * (2.0**retry))
        return rng.uniform(0.5 * ceiling, ceiling)


def parse_retry_after(value: str | None, now: float | None = None) -> float | None:
    """``Retry-After`` as seconds to wait: delta-seconds or an HTTP-date; None when absent/garbled."""
    if value is None:
        return None
    text = value.strip()
    try:
        seconds = float(text)
    except ValueError:
        try:
            when = email.utils.parsedate_to_datetime(text)
        except (TypeError, ValueError, IndexError):
            return None
        if when is None:
            return None
        seconds = when.timestamp() - (time.time() if now is None else now)
    return max(0.0, seconds)


def redact(text: str, secrets: Iterable[str]) -> str:
    for s in secrets:
        if s:
            text = text.replace(s, "***")
    return text


@dataclass
class HttpJsonClient:
    """POST/GET JSON to ``base_url`` with retries. ``open()`` creates the client, ``close()`` frees it.

    ``what`` names the service in every message (e.g. "openai endpoint"); ``hint`` is appended to
    connection failures to say what to do.
    """

    base_url: str
    what: str
    headers: Mapping[str, str] = field(default_factory=dict)
    params: Mapping[str, str] = field(default_factory=dict)
    timeout_s: float = 60.0
    retry: RetryPolicy = field(default_factory=RetryPolicy)
    secrets: tuple[str, ...] = ()
    hint: str = "check the endpoint URL and that the server is running"
    sleep: Callable[[float], None] = time.sleep
    _client: httpx.Client | None = field(default=None, init=False, repr=False)
    _rng: random.Random = field(default_factory=random.Random, init=False, repr=False)
    _lock: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False)
    requests_sent: int = field(default=0, init=False)

    def setup(self) -> None:
        if self._client is None:
            self._client = httpx.Client(
                base_url=self.base_url.rstrip("/"),
                headers=dict(self.headers),
                params=dict(self.params),
                timeout=httpx.Timeout(self.timeout_s),
            )

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def url(self, path: str) -> str:
        return f"{self.base_url.rstrip('/')}/{path.lstrip('/')}"

    def post_json(self, path: str, body: Any) -> Any:
        return self._request("POST", path, body)

    def get_json(self, path: str) -> Any:
        return self._request("GET", path, None)

    def _fail(self, message: str) -> EndpointError:
        return EndpointError(redact(" ".join(message.split()), self.secrets))

    def _request(self, method: str, path: str, body: Any) -> Any:
        if self._client is None:
            raise EndpointError(f"{self.what}: request before setup(); call setup() first")
        url = self.url(path)
        attempts = self.retry.max_retries + 1
        last = ""
        for attempt in range(attempts):
            wait: float | None = None
            try:
                with self._lock:
                    self.requests_sent += 1
                response = self._client.request(method, path if path.startswith("/") else f"/{path}", json=body)
            except httpx.TimeoutException:
                last = f"timed out after {self.timeout_s:g} s"
            except httpx.TransportError as exc:
                last = f"unreachable ({type(exc).__name__}: {exc})"
            else:
                status = response.status_code
                if status < 300:
                    try:
                        return response.json()
                    except ValueError:
                        raise self._fail(
                            f"{self.what} {url} answered {status} with a body that is not JSON: "
                            f"{response.text[:120]!r}"
                        ) from None
                if not retryable(status):
                    raise self._fail(
                        f"{self.what} {url} answered {status} {response.reason_phrase}: "
                        f"{response.text[:200]!r}; check the model name, the API key and the request options"
                    )
                last = f"answered {status} {response.reason_phrase}"
                if status in (429, 503, 529):
                    after = parse_retry_after(response.headers.get("retry-after"))
                    if after is not None:
                        wait = min(after, self.retry.retry_after_cap_s)
            if attempt + 1 >= attempts:
                break
            if wait is None:
                wait = self.retry.delay(attempt, self._rng)
            log.info(redact(f"{self.what} {url} {last}; retry {attempt + 1}/{self.retry.max_retries} "
                            f"in {wait:.2f} s", self.secrets))
            self.sleep(wait)
        hint = f"; {self.hint}" if "unreachable" in last or "timed out" in last else ""
        raise self._fail(f"{self.what} {url} {last} (gave up after {attempts} attempts){hint}")
