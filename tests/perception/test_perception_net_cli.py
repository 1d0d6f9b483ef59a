"""The network backends through the real CLI: listing, vlm-only on the demo scene, a missing API key."""

from __future__ import annotations

import json
from pathlib import Path

from tests.conftest import assert_one_line_error
from tests.perception.netfixtures import FakeServer, env, openai_reply


def test_backends_lists_each_with_its_reason(cli) -> None:  # type: ignore[no-untyped-def]
    with env(OPENAI_API_KEY=None, ANTHROPIC_API_KEY=None, PLANTORV_SAM_MODEL_DIR=None, PLANTORV_DEPTH_MODEL=None,
             PLANTORV_SEG_ENDPOINT=None):
        r = cli("backends")
    assert r.code == 0, r.err
    for name in ("sam-onnx", "concept-http", "openai", "anthropic", "vlm-only", "onnx-mono"):
        assert name in r.out
    assert "OPENAI_API_KEY" in r.out and "--model-dir" in r.out


def test_vlm_only_on_the_demo_scene_writes_a_scene(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    answer = json.dumps({"objects": [{"tag": "blue BLOCK", "description": "d", "bbox": [600, 300, 60, 50],
                                      "depth_mm": "850"}]})
    out = tmp_path / "scene.json"
    with FakeServer(lambda r: openai_reply(answer)) as srv, env(PLANTORV_CACHE_DIR=str(tmp_path / "c"),
                                                             OPENAI_API_KEY=None):
        r = cli("perceive", "--annotator", "vlm-only", "--endpoint", srv.url, "--model", "m", "-o", str(out))
    assert r.code == 0, r.err
    assert len(srv.requests) == 1 and srv.requests[0].body["model"] == "m"
    (obj,) = json.loads(out.read_text())["objects"]
    assert obj["tag"] == "Blue block" and obj["depth_mm"] == 850.0 and obj["depth_method"] == "vlm"


def test_missing_api_key_is_one_line_and_writes_nothing(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "scene.json"
    with env(OPENAI_API_KEY=None):
        r = cli("perceive", "--annotator", "openai", "-o", str(out))
    assert_one_line_error(r, "OPENAI_API_KEY")
    assert not out.exists()
