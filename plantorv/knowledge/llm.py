"""The ``llm`` goal parser: free text → goal atoms through an OpenAI-compatible or Anthropic endpoint.

The model may only answer with atoms over the scene's symbols and plantorv's five predicates: the
request carries a JSON schema whose enums are exactly those (OpenAI ``response_format`` json_schema,
Anthropic a forced tool call). The answer is validated with pydantic, then checked by clingo
(``goalcheck.lp``) against the KB; every rejection is sent back with its reasons for at most
``max_repairs`` more attempts. Construct ≠ connect: the HTTP client opens in :meth:`setup`.

HTTP goes through the shared :class:`~plantorv.net.http.HttpJsonClient` (timeouts, connection errors,
408/429/5xx retried with jittered backoff, ``Retry-After`` honoured, the API key redacted from every
message); its one-line :class:`~plantorv.errors.EndpointError` is re-raised as
:class:`~plantorv.errors.BackendUnavailableError`, the goal parser's error for "the service failed".
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from plantorv.backend import Backend
from plantorv.errors import BackendUnavailableError, ConfigError, EndpointError, LLMAnswerError
from plantorv.knowledge.checks import ARITY, check_goal, errors
from plantorv.logs import get_logger
from plantorv.model.symbolic import Atom, Derivation, Goal, SymbolicState
from plantorv.net.providers import PROVIDER_CLASSES, Provider

if TYPE_CHECKING:
    from plantorv.net.http import HttpJsonClient

log = get_logger("knowledge")

ENV_ENDPOINT = "PLANTORV_LLM_ENDPOINT"
ENV_MODEL = "PLANTORV_LLM_MODEL"
ENV_KEY = "PLANTORV_LLM_API_KEY"
DEFAULT_ENDPOINT = "https://api.openai.com/v1"

Predicate = Literal["in", "on", "on_table", "clear", "at_region"]


class LLMAtom(BaseModel):
    model_config = ConfigDict(extra="forbid")
    predicate: Predicate
    args: list[str]


class LLMAnswer(BaseModel):
    model_config = ConfigDict(extra="forbid")
    atoms: list[LLMAtom]
    left_out: list[str] = []


class LLMOptions(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    endpoint: str | None = None
    model: str | None = None
    provider: Literal["openai", "anthropic"] | None = None
    api_key_env: str | None = None
    max_repairs: int = Field(2, ge=0)
    timeout_s: float = Field(60.0, gt=0)
    # Retries per request after the first attempt: timeouts, connection errors, 408/429/5xx.
    max_retries: int = Field(2, ge=0)
    backoff_s: float = Field(1.0, ge=0)  # first backoff ceiling, doubled per retry (RetryPolicy.backoff_base_s)
    backoff_max_s: float = Field(20.0, ge=0)
    retry_after_cap_s: float = Field(60.0, ge=0)  # a server's Retry-After is honoured up to this


def _options(options: Any) -> LLMOptions:
    if options is None:
        return LLMOptions()
    if isinstance(options, LLMOptions):
        return options
    if isinstance(options, Mapping):
        data = dict(options)
    else:  # e.g. perception's BackendOptions dataclass
        data = {k: getattr(options, k) for k in ("endpoint", "model", "api_key_env", "timeout_s", "max_retries")
                if getattr(options, k, None) is not None}
    try:
        return LLMOptions.model_validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(p) for p in first["loc"])
        raise ConfigError(f"llm parser option {where}: {first['msg']}") from exc


def answer_schema(state: SymbolicState) -> dict[str, Any]:
    names = [o.symbol for o in state.objects] + [r.symbol for r in state.regions]
    return {
        "type": "object",
        "properties": {
            "atoms": {"type": "array", "items": {
                "type": "object",
                "properties": {"predicate": {"type": "string", "enum": list(ARITY)},
                               "args": {"type": "array", "items": {"type": "string", "enum": names}}},
                "required": ["predicate", "args"], "additionalProperties": False}},
            "left_out": {"type": "array", "items": {"type": "string"}},
        },
        "required": ["atoms", "left_out"],
        "additionalProperties": False,
    }


SYSTEM = (
    "You turn one instruction for a robot arm at a table into goal atoms. Predicates: in(O,T) object O "
    "rests inside tray T; on(A,B) A stands directly on B; on_table(O) O stands on the table; clear(O) "
    "nothing on O; at_region(O,R) O stands on the table inside region R. Use only the symbols listed. "
    "The goal describes the final state. Put objects the instruction mentions but cannot apply to in "
    "left_out with a short reason. Answer only with JSON that matches the schema."
)


def scene_prompt(instruction: str, state: SymbolicState) -> str:
    lines = ["Objects:"]
    for o in state.objects:
        now = [str(a) for a in state.atoms if a.args and a.args[0] == o.symbol and a.predicate != "clear"]
        bits = [o.type] + ([o.color] if o.color else []) + [f"tag {o.tag!r}"]
        lines.append(f"- {o.symbol}: {', '.join(bits)}; now {', '.join(now) or 'unknown'}")
    if state.regions:
        lines.append("Regions:")
        lines += [f"- {r.symbol}: on the table between {' and '.join(r.refs)}" for r in state.regions]
    lines.append(f"Instruction: {instruction}")
    return "\n".join(lines)


class LLMGoalParser(Backend):
    """Goal parser backend ``llm`` (registry kind ``goal-parser``)."""

    def __init__(self, options: Any = None, *, sleep: Callable[[float], None] = time.sleep) -> None:
        self.options = _options(options)
        self._sleep = sleep  # injectable so tests can see the waits without waiting
        self._client: HttpJsonClient | None = None
        self._wire: Provider | None = None  # the endpoint's protocol, chosen at setup()

    @classmethod
    def check_available(cls, options: Any = None) -> str | None:
        """An endpoint given (a local server needs no key), or a key in the environment; ``api_key_env``
        names the variable that must then be set."""
        opts = _options(options) if options is not None else LLMOptions()
        if opts.api_key_env and opts.api_key_env.lower() != "none":
            return None if os.environ.get(opts.api_key_env) else f"environment variable {opts.api_key_env} (the API key) is not set"
        if opts.endpoint or any(os.environ.get(k) for k in (ENV_ENDPOINT, ENV_KEY, "OPENAI_API_KEY", "ANTHROPIC_API_KEY")):
            return None
        return f"no endpoint or API key: set {ENV_ENDPOINT} (and {ENV_KEY}) or OPENAI_API_KEY / ANTHROPIC_API_KEY"

    # ------------------------------------------------------------------ configuration
    @property
    def endpoint(self) -> str:
        return (self.options.endpoint or os.environ.get(ENV_ENDPOINT) or DEFAULT_ENDPOINT).rstrip("/")

    @property
    def provider(self) -> Literal["openai", "anthropic"]:
        if self.options.provider:
            return self.options.provider
        return "anthropic" if "anthropic" in self.endpoint else "openai"

    def _model(self) -> str:
        model = self.options.model or os.environ.get(ENV_MODEL)
        if not model:
            raise ConfigError(f"the llm goal parser needs a model: pass --model or set {ENV_MODEL}")
        return model

    def _key(self) -> str | None:
        names = [self.options.api_key_env] if self.options.api_key_env else [
            ENV_KEY, "ANTHROPIC_API_KEY" if self.provider == "anthropic" else "OPENAI_API_KEY"]
        for n in names:
            if n and os.environ.get(n):
                return os.environ[n]
        host = self.endpoint.split("//", 1)[-1]
        if host.startswith(("127.0.0.1", "localhost", "[::1]")):
            return None  # a local server needs no key
        raise BackendUnavailableError(f"llm goal parser: no API key; set {' or '.join(n for n in names if n)}")

    # ------------------------------------------------------------------ lifecycle
    def setup(self) -> None:
        """Check model, endpoint and key, then open the HTTP client (idempotent)."""
        if self._client is not None:
            return
        from plantorv.net.http import HttpJsonClient, RetryPolicy

        self._model()
        if not self.endpoint.startswith(("http://", "https://")):
            raise ConfigError(f"llm goal parser: endpoint {self.endpoint!r} is not an http(s) URL; "
                              f"pass --endpoint http://host:port/v1 or set {ENV_ENDPOINT}")
        key = self._key()
        self._wire = PROVIDER_CLASSES[self.provider](self._model(), {})
        headers, params = self._wire.auth(key)
        o = self.options
        client = HttpJsonClient(
            base_url=self.endpoint, what="llm endpoint", headers=headers, params=params, timeout_s=o.timeout_s,
            retry=RetryPolicy(max_retries=o.max_retries, backoff_base_s=o.backoff_s,
                              backoff_max_s=o.backoff_max_s, retry_after_cap_s=o.retry_after_cap_s),
            secrets=(key,) if key else (), sleep=self._sleep,
            hint=f"check --endpoint (or {ENV_ENDPOINT}) and that the LLM server is running")
        client.setup()
        self._client = client

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> LLMGoalParser:
        self.setup()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ parsing
    def parse(self, instruction: str, state: SymbolicState) -> Goal:
        opened = self._client is None
        self.setup()
        try:
            return self._parse(instruction, state)
        finally:
            if opened:
                self.close()

    def _parse(self, instruction: str, state: SymbolicState) -> Goal:
        model = self._model()
        schema = answer_schema(state)
        messages: list[dict[str, Any]] = [{"role": "user", "content": scene_prompt(instruction, state)}]
        problems: list[str] = []
        for attempt in range(self.options.max_repairs + 1):
            raw = self._ask(model, messages, schema)
            log.debug("llm answer %d: %s", attempt + 1, raw)
            goal, problems = self._validate(raw, instruction, state)
            if goal is not None:
                notes = (f"llm answer accepted after {attempt} repair(s)",) if attempt else ()
                return goal.model_copy(update={"notes": goal.notes + notes})
            log.info("llm answer %d rejected: %s", attempt + 1, "; ".join(problems))
            messages.append({"role": "assistant", "content": raw})
            messages.append({"role": "user", "content": "Your answer was rejected: " + "; ".join(problems)
                             + ". Answer again with corrected JSON only."})
        raise LLMAnswerError(
            f"the llm goal parser's answer was rejected {self.options.max_repairs + 1} times; last: {'; '.join(problems)}"
        )

    def _validate(self, raw: str, instruction: str, state: SymbolicState) -> tuple[Goal | None, list[str]]:
        try:
            answer = LLMAnswer.model_validate(json.loads(raw))
        except json.JSONDecodeError as exc:
            return None, [f"not JSON ({exc.msg} at line {exc.lineno} column {exc.colno})"]
        except ValidationError as exc:
            return None, [f"{'.'.join(str(p) for p in e['loc'])}: {e['msg']}" for e in exc.errors()[:5]]
        if not answer.atoms:
            return None, ["no goal atoms"]
        atoms = tuple(dict.fromkeys(Atom(predicate=a.predicate, args=tuple(a.args)) for a in answer.atoms))
        goal = Goal(instruction=instruction, atoms=atoms, parser="llm", left_out=tuple(answer.left_out),
                    derivations=tuple(Derivation(atom=a, rule="llm answer, checked by goalcheck.lp") for a in atoms))
        bad = errors(check_goal(goal, state))
        if bad:
            return None, [i.message for i in bad]
        return goal, []

    # ------------------------------------------------------------------ HTTP
    def _ask(self, model: str, messages: list[dict[str, Any]], schema: dict[str, Any]) -> str:
        if self._client is None or self._wire is None:
            raise BackendUnavailableError("llm goal parser: request before setup(); call setup() first")
        path = self._wire.path(self.endpoint)
        body = self._wire.chat_body(SYSTEM, messages, schema, "set_goal")
        try:
            data = self._client.post_json(path, body)
        except EndpointError as exc:  # already one line, redacted, naming the URL and what to do
            raise BackendUnavailableError(str(exc)) from exc
        text = self._wire.structured_text(data)
        if text is None:
            raise LLMAnswerError(f"llm endpoint {self._client.url(path)}: unexpected response layout (no answer text)")
        return text
