"""The ``llm`` goal parser: free text → goal atoms through an OpenAI-compatible or Anthropic endpoint.

The model may only answer with atoms over the scene's symbols and plantorv's five predicates: the
request carries a JSON schema whose enums are exactly those (OpenAI ``response_format`` json_schema,
Anthropic a forced tool call). The answer is validated with pydantic, then checked by clingo
(``goalcheck.lp``) against the KB; every rejection is sent back with its reasons for at most
``max_repairs`` more attempts. Construct ≠ connect: the HTTP client opens in :meth:`setup`.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Mapping
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, ValidationError

from plantorv.errors import BackendUnavailableError, ConfigError, LLMAnswerError
from plantorv.knowledge.checks import ARITY, check_goal, errors
from plantorv.knowledge.state import Atom, Derivation, Goal, SymbolicState
from plantorv.logs import get_logger

log = get_logger("knowledge")

ENV_ENDPOINT = "PLANTORV_LLM_ENDPOINT"
ENV_MODEL = "PLANTORV_LLM_MODEL"
ENV_KEY = "PLANTORV_LLM_API_KEY"
DEFAULT_ENDPOINT = "https://api.openai.com/v1"
ANTHROPIC_VERSION = "2023-06-01"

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
    max_repairs: int = 2
    timeout_s: float = 60.0
    max_retries: int = 2  # HTTP 429/5xx retries per request
    backoff_s: float = 1.0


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


class LLMGoalParser:
    """Goal parser backend ``llm`` (registry kind ``goal-parser``)."""

    def __init__(self, options: Any = None) -> None:
        self.options = _options(options)
        self._client: Any = None

    @classmethod
    def check_available(cls) -> str | None:
        if any(os.environ.get(k) for k in (ENV_ENDPOINT, ENV_KEY, "OPENAI_API_KEY", "ANTHROPIC_API_KEY")):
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
        import httpx

        if self._client is None:
            self._client = httpx.Client(timeout=self.options.timeout_s)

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
        model, key = self._model(), self._key()
        schema = answer_schema(state)
        messages: list[dict[str, Any]] = [{"role": "user", "content": scene_prompt(instruction, state)}]
        problems: list[str] = []
        for attempt in range(self.options.max_repairs + 1):
            raw = self._ask(model, key, messages, schema)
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
    def _ask(self, model: str, key: str | None, messages: list[dict[str, Any]], schema: dict[str, Any]) -> str:
        if self.provider == "anthropic":
            url = self.endpoint + ("/messages" if self.endpoint.endswith("/v1") else "/v1/messages")
            headers = {"anthropic-version": ANTHROPIC_VERSION, **({"x-api-key": key} if key else {})}
            body: dict[str, Any] = {
                "model": model, "max_tokens": 1024, "system": SYSTEM, "messages": messages,
                "tools": [{"name": "set_goal", "description": "Set the goal atoms.", "input_schema": schema}],
                "tool_choice": {"type": "tool", "name": "set_goal"},
            }
        else:
            url = self.endpoint + "/chat/completions"
            headers = {"Authorization": f"Bearer {key}"} if key else {}
            body = {
                "model": model, "temperature": 0,
                "messages": [{"role": "system", "content": SYSTEM}, *messages],
                "response_format": {"type": "json_schema",
                                    "json_schema": {"name": "plantorv_goal", "strict": True, "schema": schema}},
            }
        data = self._post(url, headers, body)
        try:
            if self.provider == "anthropic":
                for block in data["content"]:
                    if block.get("type") == "tool_use":
                        return json.dumps(block["input"])
                return "".join(b.get("text", "") for b in data["content"] if b.get("type") == "text")
            return str(data["choices"][0]["message"]["content"] or "")
        except (KeyError, IndexError, TypeError, AttributeError) as exc:
            raise LLMAnswerError(f"llm endpoint {url}: unexpected response layout ({type(exc).__name__}: {exc})") from exc

    def _post(self, url: str, headers: dict[str, str], body: dict[str, Any]) -> Any:
        import httpx

        from plantorv.perception.vlm.http import redact

        assert self._client is not None
        # Header values carry the API key; nothing a server sends back may repeat it in our messages.
        secrets = [v for v in headers.values() if v] + [v.split(" ", 1)[1] for v in headers.values() if v.startswith("Bearer ")]
        for attempt in range(self.options.max_retries + 1):
            try:
                resp = self._client.post(url, json=body, headers=headers)
            except httpx.HTTPError as exc:
                raise BackendUnavailableError(redact(f"llm endpoint {url} unreachable: {exc}", secrets)) from exc
            if resp.status_code in (429, 500, 502, 503, 504) and attempt < self.options.max_retries:
                time.sleep(self.options.backoff_s * 2**attempt)
                continue
            if resp.status_code >= 400:
                said = " ".join(redact(resp.text, secrets).split())[:200]  # redact before cutting
                raise BackendUnavailableError(f"llm endpoint {url} answered HTTP {resp.status_code}: {said}")
            try:
                return resp.json()
            except ValueError as exc:
                raise LLMAnswerError(f"llm endpoint {url} did not return JSON") from exc
        raise BackendUnavailableError(f"llm endpoint {url}: still failing after {self.options.max_retries} retries")
