"""Service faults for the VLM client (perception) and the LLM goal parser (knowledge), against a scripted
127.0.0.1 server: every fault ends in an answer, a documented fallback or a one-line PlantorvError —
never another exception. Figures: requests, retries, fallbacks, errors, crashes.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from plantorv.errors import PlantorvError
from plantorv.perception.base import BackendOptions
from plantorv.perception.vlm.client import VlmClient, VlmConfig
from plantorv.perception.vlm.parsing import match_label, parse_annotation
from tests.execution.execfixtures import sort_world, symbolic
from tests.reliability.reliability_common import FIGURES
from tests.reliability.reliability_net import Act, ScriptedServer, chat, refused_url

LABELS = ["Red block", "Blue block", "Red tray", "Blue tray"]
GOOD = json.dumps({"tag": "Red block", "description": "a small red cube"})
TIMEOUT_S = 0.3
RETRIES = 2


def then_ok(*first: Act, good: Act | None = None) -> Callable[[int, Any], Act]:
    """The given faults for the first requests, then a good answer."""
    return lambda n, _body: first[n] if n < len(first) else (good or chat(GOOD))


def always(act: Act) -> Callable[[int, Any], Act]:
    return lambda _n, _body: act


# name → (script, expected outcome: answer | fallback | error)
VLM_CASES: dict[str, tuple[Callable[[int, Any], Act], str]] = {
    "healthy": (always(chat(GOOD)), "answer"),
    "slow-once": (then_ok(Act(delay_s=TIMEOUT_S * 3)), "answer"),
    "slow-always": (always(Act(delay_s=TIMEOUT_S * 3)), "error"),
    "reset-mid-body-once": (then_ok(Act(200, {"choices": [{"message": {"content": GOOD * 20}}]}, reset_mid_body=True)), "answer"),
    "429-retry-after": (then_ok(Act(429, {"error": "slow down"}, {"Retry-After": "0.01"})), "answer"),
    "429-no-retry-after": (then_ok(Act(429, {"error": "slow down"})), "answer"),
    "500-once": (then_ok(Act(500, "boom")), "answer"),
    "502-once": (then_ok(Act(502, "bad gateway")), "answer"),
    "503-once": (then_ok(Act(503, "unavailable", {"Retry-After": "0"})), "answer"),
    "500-always": (always(Act(500, "boom")), "error"),
    "body-not-json": (always(Act(200, "<html>oops</html>")), "error"),
    "content-not-json": (always(chat("I think it is a red block.")), "fallback"),
    "wrong-schema": (always(chat(json.dumps({"label": 3, "confidence": "high"}))), "fallback"),
    "tag-outside-list": (always(chat(json.dumps({"tag": "Spaceship", "description": "shiny"}))), "fallback"),
    "empty-choices": (always(Act(200, {"id": "x", "choices": []})), "fallback"),
    "400-bad-request": (always(Act(400, {"error": "bad"})), "error"),
}


def vlm_client(url: str, cache: Path, concurrency: int = 1) -> VlmClient:
    opts = BackendOptions(endpoint=url, model="m", api_key_env="none", timeout_s=TIMEOUT_S, max_retries=RETRIES,
                          concurrency=concurrency, cache_dir=cache,
                          extra={"backoff_s": "0.001", "backoff_max_s": "0.01", "retry_after_cap_s": "0.05"})
    client = VlmClient(VlmConfig.from_options(opts, provider="openai"))
    client.setup()
    return client


def ask_tag(client: VlmClient, prompt: str = "what is this?") -> str | None:
    answer = client.ask(prompt, [], parse_annotation, labels=LABELS, purpose="annotation")
    return None if answer is None else match_label(str(answer["tag"]), LABELS)


@pytest.mark.parametrize("name", list(VLM_CASES))
def test_vlm_client_survives(name: str, tmp_path: Path) -> None:
    script, expected = VLM_CASES[name]
    outcome, crash = "?", ""
    with ScriptedServer(script) as srv:
        client = vlm_client(srv.url, tmp_path / "cache")
        try:
            tag = ask_tag(client)
            outcome = "answer" if tag == "Red block" else "fallback"
        except PlantorvError as exc:
            outcome = "error"
            assert "\n" not in exc.one_line() and srv.url.split("/v1")[0] in exc.one_line()
        except Exception as exc:  # noqa: BLE001 - the figure this suite exists for
            outcome, crash = "crash", f"{type(exc).__name__}: {exc}"
        finally:
            client.close()
        n = len(srv.requests)
    FIGURES.add("service/vlm", cases=1, passed=int(outcome == expected), crashes=int(outcome == "crash"),
                requests=n, retries=max(0, n - 1) if outcome != "fallback" else 0,
                fallbacks=int(outcome == "fallback"), errors=int(outcome == "error"))
    assert outcome == expected, f"{name}: {outcome} {crash}"
    if expected == "error" and name not in ("400-bad-request", "body-not-json"):
        assert n == RETRIES + 1, f"{name}: {n} requests (want {RETRIES + 1})"


def test_vlm_refused_is_an_error_without_a_crash(tmp_path: Path) -> None:
    client = vlm_client(refused_url(), tmp_path / "cache")
    try:
        with pytest.raises(PlantorvError) as info:
            ask_tag(client)
    finally:
        client.close()
    FIGURES.add("service/vlm", cases=1, passed=1, errors=1)
    assert "127.0.0.1" in info.value.one_line()


def test_interrupted_batch_resumes_from_the_cache(tmp_path: Path) -> None:
    prompts = [f"object {i}" for i in range(6)]
    # First run: the service dies (400, not retried) on the 4th call; the first three are cached.
    with ScriptedServer(lambda n, _b: chat(GOOD) if n < 3 else Act(400, {"error": "gone"})) as srv:
        client = vlm_client(srv.url, tmp_path / "cache")
        try:
            with pytest.raises(PlantorvError):
                client.map(lambda p: ask_tag(client, p), prompts)
        finally:
            client.close()
        first = len(srv.requests)
    with ScriptedServer(always(chat(GOOD))) as srv:
        client = vlm_client(srv.url, tmp_path / "cache")
        try:
            tags = client.map(lambda p: ask_tag(client, p), prompts)
        finally:
            client.close()
        asked = [r["body"]["messages"][0]["content"] for r in srv.requests]
    again = len(asked)
    FIGURES.add("service/resume", cases=1, passed=int(again == 3), requests=first + again)
    FIGURES.note("service/resume", f"batch of 6: {first} requests before the failure, {again} after the restart "
                 "(finished calls came from the cache)")
    assert tags == ["Red block"] * 6
    assert again == 3, f"the rerun repeated finished calls: {again} requests"
    assert not any("object 0" in json.dumps(a) for a in asked)


# -- the LLM goal parser (knowledge) --------------------------------------------------------------

GOAL = json.dumps({"atoms": [{"predicate": "in", "args": ["b_red", "t_red"]}], "left_out": []})
LLM_CASES: dict[str, tuple[Callable[[int, Any], Act], str]] = {
    "healthy": (always(chat(GOAL)), "answer"),
    "429-retry-after": (then_ok(Act(429, {"error": "x"}, {"Retry-After": "0.01"}), good=chat(GOAL)), "answer"),
    "429-no-retry-after": (then_ok(Act(429, {"error": "x"}), good=chat(GOAL)), "answer"),
    "timeout-then-ok": (then_ok(Act(delay_s=TIMEOUT_S * 3), good=chat(GOAL)), "answer"),
    "500-502-503": (then_ok(Act(500), Act(502), good=chat(GOAL)), "answer"),
    "503-always": (always(Act(503, "down")), "error"),
    "slow": (always(Act(delay_s=TIMEOUT_S * 3)), "error"),
    "reset-mid-body": (always(Act(200, {"choices": [{"message": {"content": GOAL * 10}}]}, reset_mid_body=True)), "error"),
    "body-not-json": (always(Act(200, "<html/>")), "error"),
    "wrong-schema": (always(chat(json.dumps({"goal": "in b_red t_red"}))), "error"),
    "unknown-symbol": (always(chat(json.dumps({"atoms": [{"predicate": "in", "args": ["b_green", "t_red"]}],
                                                "left_out": []}))), "error"),
    "repair-then-ok": (then_ok(chat("not json"), good=chat(GOAL)), "answer"),
    "empty-choices": (always(Act(200, {"choices": []})), "error"),
}


@pytest.mark.parametrize("name", list(LLM_CASES))
def test_llm_goal_parser_survives(name: str) -> None:
    from plantorv.knowledge.llm import LLMGoalParser

    script, expected = LLM_CASES[name]
    state = symbolic(sort_world())
    outcome, crash = "?", ""
    with ScriptedServer(script) as srv:
        parser = LLMGoalParser({"endpoint": srv.url, "model": "m", "timeout_s": TIMEOUT_S, "max_retries": RETRIES,
                                "backoff_s": 0.001, "max_repairs": 1})
        try:
            goal = parser.parse("put the red block in the red tray", state)
            outcome = "answer" if [str(a) for a in goal.atoms] == ["in(b_red,t_red)"] else "wrong"
        except PlantorvError as exc:
            outcome = "error"
            assert "\n" not in exc.one_line()
        except Exception as exc:  # noqa: BLE001
            outcome, crash = "crash", f"{type(exc).__name__}: {exc}"
        n = len(srv.requests)
    FIGURES.add("service/llm", cases=1, passed=int(outcome == expected), crashes=int(outcome == "crash"),
                requests=n, errors=int(outcome == "error"))
    assert outcome == expected, f"{name}: {outcome} {crash}"


# -- through the real CLI ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from tests.reliability.reliability_common import run_cli

    root = tmp_path_factory.mktemp("service-ds")
    assert run_cli(["sim", "render", "-o", root / "ds", "--scale", "0.25", "--no-noise"]).code == 0
    return root / "ds"


CLI_CASES: dict[str, tuple[Callable[[int, Any], Act], str]] = {
    "tag-outside-list": (always(chat(json.dumps({"tag": "Spaceship", "description": "shiny"}))), "fallback"),
    "content-not-json": (always(chat("no idea")), "fallback"),
    "401-unauthorised": (always(Act(401, {"error": "bad key"})), "error"),
}


@pytest.mark.parametrize("name", list(CLI_CASES))
def test_perceive_with_a_faulty_vlm_falls_back_or_fails_in_one_line(name: str, small_dataset: Path,
                                                                     tmp_path: Path) -> None:
    from tests.reliability.reliability_common import run_cli

    script, expected = CLI_CASES[name]
    out = tmp_path / "scene.json"
    old = os.environ.get("PLANTORV_CACHE_DIR")
    os.environ["PLANTORV_CACHE_DIR"] = str(tmp_path / "cache")
    try:
        with ScriptedServer(script) as srv:
            o = run_cli(["perceive", "--scene-dir", small_dataset, "--frame", "1", "--annotator", "openai",
                         "--endpoint", srv.url, "--model", "m", "-o", out])
            n = len(srv.requests)
    finally:
        if old is None:
            os.environ.pop("PLANTORV_CACHE_DIR", None)
        else:
            os.environ["PLANTORV_CACHE_DIR"] = old
    if expected == "fallback":
        ok = o.code == 0 and out.is_file() and all(
            obj["tag"] == "Unknown object" for obj in json.loads(out.read_text())["objects"])
    else:
        ok = o.code == 2 and len(o.error_lines) == 1 and not out.exists() and "Traceback" not in o.err
    FIGURES.add("service/cli", cases=1, passed=int(ok), crashes=int(o.code == 1), requests=n,
                fallbacks=int(expected == "fallback" and ok), tracebacks=int("Traceback" in o.err))
    assert ok, (name, o.code, o.err[-300:])
