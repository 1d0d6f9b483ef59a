"""Secrets: an API key in the environment reaches the service (checked) but never any artefact: stdout,
stderr at -vv (log lines, error lines, tracebacks), the run folder, scene files, the answer cache.

The scripted server is hostile: besides honest answers it echoes the Authorization header back in
error bodies, which a client that quotes error bodies would then print.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.reliability.reliability_common import FIGURES, run_cli
from tests.reliability.reliability_net import Act, ScriptedServer, chat

SECRET = "sk-test-SECRET123"
KEY_ENV = "OPENAI_API_KEY"
ANNOTATION = json.dumps({"tag": "Red block", "description": "a red cube"})
GOAL = json.dumps({"atoms": [], "left_out": []})

KNOWN_LEAKS: dict[str, str] = {}  # fixed: the LLM goal parser redacts header values from error bodies


@pytest.fixture
def secret_env(tmp_path: Path) -> Iterator[Path]:
    saved = {k: os.environ.get(k) for k in (KEY_ENV, "PLANTORV_CACHE_DIR", "PLANTORV_DEBUG")}
    os.environ[KEY_ENV] = SECRET
    os.environ["PLANTORV_CACHE_DIR"] = str(tmp_path / "cache")
    try:
        yield tmp_path
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def echo_key(status: int) -> Callable[[int, Any], Act]:
    """A server that quotes the caller's credentials back in its error body."""
    return lambda _n, _body: Act(status, {"error": {"message": "invalid key", "echo": "Bearer " + SECRET}})


def leaks_in(tree: Path) -> list[str]:
    found = []
    for p in tree.rglob("*"):
        if p.is_file() and SECRET.encode() in p.read_bytes():
            found.append(str(p.relative_to(tree)))
    return found


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("secrets-ds")
    assert run_cli(["sim", "render", "-o", root / "ds", "--scale", "0.25", "--no-noise"]).code == 0
    # Fast retries so a failing service does not slow the suite down (the policy itself is tested elsewhere).
    (root / "fast.toml").write_text('[perception]\ntimeout_s = 2\n[perception.options]\n'
                                    'max_retries = "1"\nbackoff_s = "0.001"\nbackoff_max_s = "0.01"\n')
    return root


def _scenarios(url: str, tmp: Path, ds: Path) -> dict[str, list[str]]:
    return {
        "perceive-openai": ["-vv", "perceive", "--annotator", "openai", "--endpoint", url, "--model", "m",
                            "--scene-dir", str(ds / "ds"), "--frame", "1", "-o", str(tmp / "out" / "scene.json")],
        "solve-openai": ["-vv", "solve", "put blocks in matching trays", "--annotator", "openai", "--endpoint", url,
                         "--model", "m", "--api-key-env", KEY_ENV, "--scale", "0.25", "--config",
                         str(ds / "fast.toml"), "-o", str(tmp / "out" / "run")],
        "explain-llm": ["-vv", "explain", "sim:demo:trays", "put the red block in the red tray", "--parser", "llm",
                        "--endpoint", url, "--model", "m", "--api-key-env", KEY_ENV],
    }


SCRIPTS: dict[str, tuple[str, Callable[[int, Any], Act]]] = {
    "perceive-openai": ("perceive-openai", lambda _n, _b: chat(ANNOTATION)),
    "perceive-openai-echo": ("perceive-openai", echo_key(401)),
    "solve-openai": ("solve-openai", lambda _n, _b: chat(ANNOTATION)),
    "solve-openai-echo": ("solve-openai", echo_key(500)),
    "explain-llm": ("explain-llm", lambda _n, _b: chat(GOAL)),
    "explain-llm-echo": ("explain-llm", echo_key(401)),
}


def _mark(name: str) -> Any:
    marks = [pytest.mark.xfail(strict=True, reason=KNOWN_LEAKS[name])] if name in KNOWN_LEAKS else []
    return pytest.param(name, id=name, marks=marks)


@pytest.mark.parametrize("name", [_mark(n) for n in SCRIPTS])
def test_the_key_is_used_but_never_written(name: str, secret_env: Path, small_dataset: Path) -> None:
    scenario, script = SCRIPTS[name]
    with ScriptedServer(script) as srv:
        argv = _scenarios(srv.url, secret_env, small_dataset)[scenario]
        o = run_cli(argv, cwd=secret_env)
        auth = [r["headers"].get("Authorization", "") for r in srv.requests]
    sent = bool(auth) and all(a == f"Bearer {SECRET}" for a in auth)
    where = (["stdout"] if SECRET in o.out else []) + (["stderr"] if SECRET in o.err else [])
    where += leaks_in(secret_env)
    FIGURES.add("secrets", cases=1, passed=int(sent and not where and o.code in (0, 2)), leaks=len(where),
                xfail=int(bool(where) and name in KNOWN_LEAKS), crashes=int(o.code == 1),
                requests=len(auth))
    assert o.code in (0, 2), o.err[-500:]
    assert sent, f"the key did not reach the service: {auth[:2]}"
    assert not where, f"{name}: the key leaked into {where}"


@pytest.mark.slow
@pytest.mark.parametrize("name", [_mark(n) for n in SCRIPTS])
def test_the_key_never_appears_in_a_fresh_process(name: str, tmp_path: Path, small_dataset: Path) -> None:
    """As above in a subprocess at -vv, where PLANTORV_DEBUG prints full tracebacks of errors."""
    scenario, script = SCRIPTS[name]
    env = {**os.environ, KEY_ENV: SECRET, "PLANTORV_CACHE_DIR": str(tmp_path / "cache")}
    with ScriptedServer(script) as srv:
        argv = _scenarios(srv.url, tmp_path, small_dataset)[scenario]
        proc = subprocess.run([sys.executable, "-c", "from plantorv.cli.app import main; main()", *argv],
                              capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    where = (["stdout"] if SECRET in proc.stdout else []) + (["stderr"] if SECRET in proc.stderr else [])
    where += leaks_in(tmp_path)
    FIGURES.add("secrets/subprocess", cases=1, passed=int(not where and proc.returncode in (0, 2)),
                leaks=len(where), xfail=int(bool(where) and name in KNOWN_LEAKS),
                crashes=int(proc.returncode == 1))  # -vv prints tracebacks by design: grepped, not counted
    assert proc.returncode in (0, 2), proc.stderr[-500:]
    assert not where, f"{name}: the key leaked into {where}"


def test_debug_output_does_not_leak_into_the_next_in_process_run(capsys: pytest.CaptureFixture[str]) -> None:
    """-vv turns on tracebacks for its own run only (tests and tools call run() many times)."""
    from plantorv.cli.app import run

    os.environ.pop("PLANTORV_DEBUG", None)
    assert run(["-vv", "facts", "no-such-scene.json"]) == 2
    assert "PLANTORV_DEBUG" not in os.environ
    capsys.readouterr()
    assert run(["facts", "no-such-scene.json"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("\n") == 1, err
