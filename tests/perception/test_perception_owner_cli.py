"""``plantorv perceive`` backend options: --api-key-env/--timeout/--concurrency/--cache-dir/--option reach the
backends, bad values are one-line errors, and an HTTP failure names the endpoint (not the input files)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantorv.io.images import write_depth, write_rgb
from tests.conftest import assert_one_line_error
from tests.perception.netfixtures import FakeServer, Reply, env, openai_reply
from tests.perception.perception_core_synth import demo_objects, frame_of, small_rig
from tests.perception.test_perception_core_cli import _rig_yaml


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    d = tmp_path_factory.mktemp("perceive_opts")
    frame, _ = frame_of(demo_objects(), small_rig(480, 270))
    write_rgb(d / "rgb.png", frame.rgb)
    write_depth(d / "depth.png", frame.depth)
    return ["--rgb", str(d / "rgb.png"), "--depth", str(d / "depth.png"), "--rig", str(_rig_yaml(d / "rig.yaml"))]


def test_options_reach_the_backend(cli, files: list[str], tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    answer = json.dumps({"objects": [{"tag": "Blue block", "bbox": [100, 60, 30, 20], "depth_mm": 800}]})
    out, cache = tmp_path / "s.json", tmp_path / "cache"
    with FakeServer(lambda r: openai_reply(answer)) as srv, env(MY_KEY="sekret", PLANTORV_CACHE_DIR=None):
        r = cli("perceive", *files, "--annotator", "vlm-only", "--endpoint", srv.url, "--model", "m",
                "--api-key-env", "MY_KEY", "--timeout", "5", "--concurrency", "2", "--cache-dir", str(cache),
                "--option", "max_tokens=77", "-o", str(out))
    assert r.code == 0, r.err
    (req,) = srv.requests
    assert req.headers.get("authorization") == "Bearer sekret"
    assert req.body["max_completion_tokens"] == 77  # from --option max_tokens
    assert any(cache.rglob("*")), "the answer was not cached in --cache-dir"


def test_endpoint_failure_names_the_endpoint(cli, files: list[str], tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "s.json"
    with FakeServer(lambda r: Reply(400, {"error": "bad model"})) as srv, env(PLANTORV_CACHE_DIR=None):
        r = cli("perceive", *files, "--annotator", "vlm-only", "--endpoint", srv.url, "--model", "m",
                "--api-key-env", "none", "-o", str(out))
    assert_one_line_error(r, srv.url, "400")
    assert "depth.png" not in r.err
    assert not out.exists()


@pytest.mark.parametrize(("args", "needle"), [
    (["--option", "novalue"], "--option"),
    (["--option", "=x"], "--option"),
    (["--timeout", "0"], "--timeout"),
    (["--concurrency", "0"], "--concurrency"),
])
def test_bad_option_values_are_one_line_errors(cli, files: list[str], tmp_path: Path, args: list[str],  # type: ignore[no-untyped-def]
                                               needle: str) -> None:
    out = tmp_path / "s.json"
    r = cli("perceive", *files, *args, "-o", str(out))
    assert_one_line_error(r, needle)
    assert not out.exists()
