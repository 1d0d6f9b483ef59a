"""The llm goal parser's HTTP behaviour through the shared client, against a real server on 127.0.0.1.

Retry-After, timeouts, refused connections and key redaction; waits go through an injected ``sleep``
so nothing here really waits for a backoff.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Callable
from typing import Any

import pytest

from plantorv.errors import BackendUnavailableError, ConfigError
from plantorv.io.scenefile import load_scene
from plantorv.knowledge.facts import build_state
from plantorv.knowledge.llm import LLMGoalParser
from plantorv.net.http import HttpJsonClient
from tests.knowledge.knowledge_catalogue import SCENES
from tests.reliability.reliability_net import Act, ScriptedServer, chat, refused_url

STATE = build_state(load_scene(SCENES / "paper_tower.json"))
TEXT = "the yellow one goes to the blue tray with the red one on it"
GOOD = json.dumps({"atoms": [{"predicate": "in", "args": ["yellow_block", "blue_tray"]},
                             {"predicate": "on", "args": ["red_block", "yellow_block"]}], "left_out": []})
SECRET = "sk-llm-SECRET-4242"


def then_ok(*first: Act) -> Callable[[int, Any], Act]:
    return lambda n, _body: first[n] if n < len(first) else chat(GOOD)


def parser(url: str, sleeps: list[float], **kw: Any) -> LLMGoalParser:
    return LLMGoalParser({"endpoint": url, "model": "m", "max_repairs": 0, **kw}, sleep=sleeps.append)


def test_429_retry_after_is_honoured_and_capped() -> None:
    script = then_ok(Act(429, {"error": "slow down"}, {"Retry-After": "7"}),
                     Act(429, {"error": "slow down"}, {"Retry-After": "1000"}))
    sleeps: list[float] = []
    with ScriptedServer(script) as srv:
        goal = parser(srv.url, sleeps, max_retries=2, retry_after_cap_s=30).parse(TEXT, STATE)
        n = len(srv.requests)
    assert len(goal.atoms) == 2 and n == 3
    assert sleeps == [7.0, 30.0]  # the server's wait, then the cap — not the 1 s default backoff


def test_429_without_retry_after_uses_the_jittered_backoff() -> None:
    sleeps: list[float] = []
    with ScriptedServer(then_ok(Act(429, {"error": "slow down"}), Act(503, "down"))) as srv:
        goal = parser(srv.url, sleeps, max_retries=2, backoff_s=0.4).parse(TEXT, STATE)
    assert len(goal.atoms) == 2
    assert len(sleeps) == 2 and 0.2 <= sleeps[0] <= 0.4 and 0.4 <= sleeps[1] <= 0.8


def test_a_timeout_is_retried_then_succeeds() -> None:
    sleeps: list[float] = []
    with ScriptedServer(then_ok(Act(delay_s=2.0))) as srv:
        goal = parser(srv.url, sleeps, timeout_s=0.2, max_retries=1).parse(TEXT, STATE)
        n = len(srv.requests)
    assert len(goal.atoms) == 2 and n == 2 and len(sleeps) == 1


def test_a_connection_reset_mid_body_is_retried() -> None:
    broken = Act(200, {"choices": [{"message": {"content": GOOD * 10}}]}, reset_mid_body=True)
    sleeps: list[float] = []
    with ScriptedServer(then_ok(broken)) as srv:
        goal = parser(srv.url, sleeps, max_retries=1).parse(TEXT, STATE)
        n = len(srv.requests)
    assert len(goal.atoms) == 2 and n == 2


def test_always_slow_gives_up_in_one_line_after_all_attempts() -> None:
    sleeps: list[float] = []
    with ScriptedServer(lambda _n, _b: Act(delay_s=2.0)) as srv:
        with pytest.raises(BackendUnavailableError) as info:
            parser(srv.url, sleeps, timeout_s=0.15, max_retries=1).parse(TEXT, STATE)
        n = len(srv.requests)
    line = info.value.one_line()
    assert n == 2 and len(sleeps) == 1
    assert "timed out after 0.15 s" in line and "gave up after 2 attempts" in line and "\n" not in str(info.value)


def test_connection_refused_is_retried_then_fails_naming_the_endpoint() -> None:
    url = refused_url()
    sleeps: list[float] = []
    with parser(url, sleeps, max_retries=2) as p:
        client = p._client
        with pytest.raises(BackendUnavailableError) as info:
            p.parse(TEXT, STATE)
    assert isinstance(client, HttpJsonClient) and client.requests_sent == 3 and len(sleeps) == 2
    message = str(info.value)
    assert "\n" not in message
    assert f"llm endpoint {url}/chat/completions unreachable" in message
    assert "gave up after 3 attempts" in message and "check --endpoint" in message


@pytest.mark.parametrize(("provider", "act"), [
    ("openai", Act(401, {"error": {"message": "invalid key", "echo": "Bearer " + SECRET}})),
    ("openai", Act(200, "<html>login as " + SECRET + "</html>")),
    ("anthropic", Act(403, {"error": {"type": "permission_error", "x-api-key": SECRET}})),
])
def test_an_echoed_api_key_never_appears_in_the_error(provider: str, act: Act, monkeypatch: pytest.MonkeyPatch,
                                                      caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setenv("PLANTORV_LLM_API_KEY", SECRET)
    sleeps: list[float] = []
    with ScriptedServer(lambda _n, _b: act) as srv, caplog.at_level(logging.DEBUG, logger="plantorv"):
        with pytest.raises(BackendUnavailableError) as info:
            parser(srv.url, sleeps, provider=provider).parse(TEXT, STATE)
        headers = srv.requests[0]["headers"]
    sent = headers.get("Authorization") == f"Bearer {SECRET}" or headers.get("x-api-key") == SECRET
    assert sent, headers  # the key was really used ...
    assert SECRET not in str(info.value) and SECRET not in caplog.text  # ... and never repeated
    assert "***" in str(info.value) and srv.url in str(info.value)


def test_a_5xx_echoing_the_key_is_retried_and_redacted(monkeypatch: pytest.MonkeyPatch,
                                                       caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setenv("PLANTORV_LLM_API_KEY", SECRET)
    sleeps: list[float] = []
    echo = Act(500, {"error": "boom for " + SECRET}, {"X-Debug": SECRET})
    with ScriptedServer(lambda _n, _b: echo) as srv, caplog.at_level(logging.DEBUG, logger="plantorv"):
        with pytest.raises(BackendUnavailableError, match="answered 500") as info:
            parser(srv.url, sleeps, max_retries=2).parse(TEXT, STATE)
        n = len(srv.requests)
    assert n == 3 and SECRET not in str(info.value) and SECRET not in caplog.text


def test_lifecycle_and_option_mapping() -> None:
    p = LLMGoalParser({"endpoint": "http://127.0.0.1:9/v1", "model": "m", "timeout_s": 3, "max_retries": 5,
                       "backoff_s": 0.25, "backoff_max_s": 4, "retry_after_cap_s": 9})
    assert p._client is None  # construct ≠ connect
    p.setup()
    client = p._client
    assert isinstance(client, HttpJsonClient) and client.timeout_s == 3
    assert (client.retry.max_retries, client.retry.backoff_base_s, client.retry.backoff_max_s,
            client.retry.retry_after_cap_s) == (5, 0.25, 4, 9)
    p.setup()
    assert p._client is client  # idempotent
    p.close()
    assert p._client is None


@pytest.mark.parametrize(("options", "needle"), [
    ({"endpoint": "127.0.0.1:8000/v1", "model": "m"}, "not an http"),
    ({"endpoint": "http://127.0.0.1:9/v1", "model": "m", "max_retries": -1}, "max_retries"),
    ({"endpoint": "http://127.0.0.1:9/v1", "model": "m", "timeout_s": 0}, "timeout_s"),
])
def test_bad_http_options_are_one_line_config_errors(options: dict[str, Any], needle: str) -> None:
    with pytest.raises(ConfigError, match=needle) as info:
        LLMGoalParser(options).setup()
    assert "\n" not in str(info.value)
