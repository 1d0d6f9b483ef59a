"""The llm goal parser against a real HTTP server on 127.0.0.1 with scripted answers."""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import pytest

from plantorv.errors import BackendUnavailableError, ConfigError, LLMAnswerError
from plantorv.io.scenefile import load_scene
from plantorv.knowledge.facts import build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.knowledge.llm import LLMGoalParser
from tests.knowledge.knowledge_catalogue import SCENES
from tests.netserver import FakeServer, Reply, Request

STATE = build_state(load_scene(SCENES / "paper_tower.json"))
TEXT = "the yellow one goes to the blue tray with the red one on it"
GOOD = {"atoms": [{"predicate": "in", "args": ["yellow_block", "blue_tray"]},
                  {"predicate": "on", "args": ["red_block", "yellow_block"]}], "left_out": []}


@dataclass
class Script:
    """Scripted replies: (status, body) per request, in order; the last one repeats."""

    replies: list[tuple[int, Any]]
    requests: list[tuple[str, dict[str, str], dict[str, Any]]] = field(default_factory=list)

    def next(self) -> tuple[int, Any]:
        return self.replies.pop(0) if len(self.replies) > 1 else self.replies[0]


@pytest.fixture
def server() -> Iterator[tuple[str, Script]]:
    script = Script([(200, {})])

    def reply(req: Request) -> Reply:
        script.requests.append((req.path, req.raw_headers, req.body))
        status, body = script.next()
        return Reply(status, body)

    with FakeServer(reply) as srv:
        yield srv.url, script


def openai(answer: Any) -> tuple[int, Any]:
    content = answer if isinstance(answer, str) else json.dumps(answer)
    return 200, {"choices": [{"message": {"role": "assistant", "content": content}}]}


def opts(url: str, **kw: Any) -> dict[str, Any]:
    return {"endpoint": f"{url}/v1", "model": "test-model", "backoff_s": 0.0, **kw}


def test_openai_answer_is_schema_bound_and_accepted(server: tuple[str, Script], monkeypatch: pytest.MonkeyPatch) -> None:
    url, script = server
    monkeypatch.setenv("PLANTORV_LLM_API_KEY", "sk-test")
    script.replies = [openai(GOOD)]
    goal = parse_instruction(TEXT, STATE, parser="llm", options=opts(url))
    assert [str(a) for a in goal.atoms] == ["in(yellow_block,blue_tray)", "on(red_block,yellow_block)"]
    assert goal.parser == "llm"
    path, headers, body = script.requests[0]
    assert path == "/v1/chat/completions"
    assert headers["Authorization"] == "Bearer sk-test"
    assert body["model"] == "test-model"
    schema = body["response_format"]["json_schema"]["schema"]
    names = schema["properties"]["atoms"]["items"]["properties"]["args"]["items"]["enum"]
    assert set(names) == {o.symbol for o in STATE.objects} | {"between_blue_tray_red_tray"}
    assert "yellow_block: block, yellow" in body["messages"][1]["content"]


def test_wrong_first_answer_is_repaired(server: tuple[str, Script]) -> None:
    url, script = server
    wrong = {"atoms": [{"predicate": "in", "args": ["yellow_block", "blue_tray"]},
                       {"predicate": "in", "args": ["yellow_block", "red_tray"]}], "left_out": []}
    script.replies = [openai(wrong), openai(GOOD)]
    goal = parse_instruction(TEXT, STATE, parser="llm", options=opts(url))
    assert len(script.requests) == 2
    assert "after 1 repair" in " ".join(goal.notes)
    feedback = script.requests[1][2]["messages"][-1]["content"]
    assert "rejected" in feedback and "two places" in feedback
    assert script.requests[1][2]["messages"][-2] == {"role": "assistant", "content": json.dumps(wrong)}


def test_unfixable_answer_gives_up_after_the_repairs(server: tuple[str, Script]) -> None:
    url, script = server
    script.replies = [openai({"atoms": [{"predicate": "in", "args": ["red_block", "yellow_block"]}], "left_out": []})]
    with pytest.raises(LLMAnswerError, match="rejected 3 times.*not a tray") as info:
        parse_instruction(TEXT, STATE, parser="llm", options=opts(url, max_repairs=2))
    assert len(script.requests) == 3 and "\n" not in str(info.value)


@pytest.mark.parametrize(("answer", "needle"), [
    ("this is not json", "not JSON"),
    ({"atoms": [{"predicate": "under", "args": ["red_block"]}], "left_out": []}, "atoms.0.predicate"),
    ({"atoms": [], "left_out": []}, "no goal atoms"),
    ({"atoms": [{"predicate": "in", "args": ["ghost", "red_tray"]}], "left_out": []}, "ghost is not an object"),
])
def test_unparsable_or_invalid_answer(server: tuple[str, Script], answer: Any, needle: str) -> None:
    url, script = server
    script.replies = [openai(answer)]
    with pytest.raises(LLMAnswerError, match=needle):
        parse_instruction(TEXT, STATE, parser="llm", options=opts(url, max_repairs=0))


def test_anthropic_tool_call(server: tuple[str, Script]) -> None:
    url, script = server
    script.replies = [(200, {"content": [{"type": "tool_use", "name": "set_goal", "input": GOOD}]})]
    goal = LLMGoalParser({"endpoint": url, "model": "claude-test", "provider": "anthropic"}).parse(TEXT, STATE)
    assert len(goal.atoms) == 2
    path, headers, body = script.requests[0]
    assert path == "/v1/messages" and headers["anthropic-version"] == "2023-06-01"
    assert body["tool_choice"] == {"type": "tool", "name": "set_goal"}
    assert body["tools"][0]["input_schema"]["required"] == ["atoms", "left_out"]


def test_http_retry_then_success_and_hard_failure(server: tuple[str, Script]) -> None:
    url, script = server
    script.replies = [(503, {"error": "busy"}), openai(GOOD)]
    assert len(parse_instruction(TEXT, STATE, parser="llm", options=opts(url)).atoms) == 2
    script.replies = [(401, {"error": "bad key"})]
    with pytest.raises(BackendUnavailableError, match="answered 401"):
        parse_instruction(TEXT, STATE, parser="llm", options=opts(url))


def test_configuration_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PLANTORV_LLM_MODEL", raising=False)
    with pytest.raises(ConfigError, match="needs a model"):
        LLMGoalParser({"endpoint": "http://127.0.0.1:9/v1"}).parse(TEXT, STATE)
    for k in ("PLANTORV_LLM_API_KEY", "OPENAI_API_KEY"):
        monkeypatch.delenv(k, raising=False)
    with pytest.raises(BackendUnavailableError, match="no API key"):
        LLMGoalParser({"endpoint": "https://llm.example.com/v1", "model": "m"}).parse(TEXT, STATE)
    with pytest.raises(ConfigError, match="max_repairs"):
        LLMGoalParser({"max_repairs": "many"})
    parser = LLMGoalParser({"endpoint": "http://127.0.0.1:9/v1", "model": "m"})
    assert parser._client is None  # construct ≠ connect


def test_unreachable_endpoint() -> None:
    with pytest.raises(BackendUnavailableError, match="unreachable"):
        LLMGoalParser({"endpoint": "http://127.0.0.1:9/v1", "model": "m", "timeout_s": 2, "backoff_s": 0.0}).parse(
            TEXT, STATE)


def test_explain_cli_with_llm(server: tuple[str, Script], cli: Any) -> None:
    from tests.conftest import assert_one_line_error

    url, script = server
    script.replies = [openai(GOOD)]
    r = cli("explain", SCENES / "paper_tower.json", TEXT, "--parser", "llm", "--endpoint", f"{url}/v1", "--model", "m")
    assert r.code == 0, r.err
    assert "in(yellow_block,blue_tray)" in r.out and "rule: llm answer" in r.out
    script.replies = [openai("nope")]
    r = cli("explain", SCENES / "paper_tower.json", TEXT, "--parser", "llm", "--endpoint", f"{url}/v1", "--model", "m",
            "--repairs", "0")
    assert_one_line_error(r, "not JSON")
