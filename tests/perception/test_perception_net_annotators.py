"""openai / anthropic annotators against local servers that speak each protocol, faults included."""

from __future__ import annotations

import base64
import json
import logging
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv import registry
from plantorv.errors import BackendUnavailableError, EndpointError
from plantorv.perception.base import UNKNOWN_TAG, Segment
from plantorv.perception.vlm.annotators import AnthropicAnnotator, OpenAIAnnotator
from plantorv.perception.vlm.parsing import extract_json, match_label
from tests.perception.netfixtures import (
    FakeServer,
    Reply,
    Request,
    anthropic_reply,
    blocks_image,
    env,
    free_port,
    make_ctx,
    openai_reply,
    options,
    request_text,
    sequence,
)

KEY = "sk-plantorv-TEST-abcdef0123"
LABELS = ("Red block", "Green block", "Blue block")


@pytest.fixture(autouse=True)
def _key() -> object:
    with env(PLANTORV_TEST_KEY=KEY):
        yield


def segments() -> list[Segment]:
    _, masks = blocks_image()
    return [Segment(mask=masks[n]) for n in ("red", "green", "blue")]


def colour_of_crop(req: Request, provider: str) -> str:
    """The fake VLM 'looks' at the crop: the dominant saturated colour of the second image."""
    content = req.body["messages"][0]["content"]
    if provider == "openai":
        urls = [p["image_url"]["url"] for p in content if p["type"] == "image_url"]
        data = base64.b64decode(urls[1].split(",", 1)[1])
    else:
        data = base64.b64decode([p for p in content if p["type"] == "image"][1]["source"]["data"])
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)[..., ::-1].reshape(-1, 3).astype(int)
    bright = img[img.max(axis=1) > 150]
    return ["red", "green", "blue"][int(np.argmax(bright.mean(axis=0)))]


def vlm(provider: str, fmt: str = 'Sure!\n```json\n{{"tag": "{c} BLOCK", "description": "a {c} one"}}\n```') -> object:
    reply = openai_reply if provider == "openai" else anthropic_reply

    def script(req: Request) -> Reply:
        c = colour_of_crop(req, provider)
        return reply(fmt.format(c=c, C=c.capitalize()))

    return script


@pytest.mark.parametrize("cls,provider", [(OpenAIAnnotator, "openai"), (AnthropicAnnotator, "anthropic")])
def test_annotates_each_object_through_the_protocol(tmp_path: Path, cls: type, provider: str) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm(provider)) as srv:  # type: ignore[arg-type]
        ann = cls(options(srv.url, tmp_path))
        ann.setup()
        out = ann.annotate(make_ctx(rgb, LABELS), segments())
        ann.close()
    assert [a.tag for a in out] == ["Red block", "Green block", "Blue block"]  # case-normalised into the list
    assert out[0].description == "a red one"
    assert len(srv.requests) == 3
    req = srv.requests[0]
    text = request_text(req)
    for label in (*LABELS, UNKNOWN_TAG):
        assert f'"{label}"' in text
    assert "FIRST image is the whole scene" in text
    if provider == "openai":
        assert req.path == "/chat/completions"
        assert req.headers["authorization"] == f"Bearer {KEY}"
        parts = req.body["messages"][0]["content"]
        assert [p["type"] for p in parts] == ["text", "image_url", "image_url"]
        assert parts[1]["image_url"]["url"].startswith("data:image/png;base64,")
        assert req.body["model"] == "test-model"
    else:
        assert req.path == "/v1/messages"
        assert req.headers["x-api-key"] == KEY and req.headers["anthropic-version"] == "2023-06-01"
        blocks = req.body["messages"][0]["content"]
        assert [b["type"] for b in blocks] == ["image", "image", "text"]
        assert blocks[0]["source"]["type"] == "base64" and blocks[0]["source"]["media_type"] == "image/png"
        assert req.body["max_tokens"] >= 1
    # first image = the scene (full 64x48 frame), second = the crop
    scene = _image(req, provider, 0)
    assert scene.shape[:2] == rgb.shape[:2]


def _image(req: Request, provider: str, i: int) -> np.ndarray:
    content = req.body["messages"][0]["content"]
    if provider == "openai":
        url = [p for p in content if p["type"] == "image_url"][i]["image_url"]["url"]
        data = base64.b64decode(url.split(",", 1)[1])
    else:
        data = base64.b64decode([p for p in content if p["type"] == "image"][i]["source"]["data"])
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def test_azure_mode_uses_api_key_header_and_api_version(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm("openai")) as srv:  # type: ignore[arg-type]
        ann = OpenAIAnnotator(options(srv.url + "/openai/deployments/gpt", tmp_path, api_version="2024-12-01-preview"))
        ann.setup()
        ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    req = srv.requests[0]
    assert req.path == "/openai/deployments/gpt/chat/completions"
    assert req.query["api-version"] == ["2024-12-01-preview"]
    assert req.headers["api-key"] == KEY and "authorization" not in req.headers


def test_tag_outside_the_list_becomes_unknown(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(sequence(openai_reply('{"tag": "Purple dragon", "description": "?"}'))) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path))
        ann.setup()
        out = ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    assert out[0].tag == UNKNOWN_TAG and out[0].confidence < 1


@pytest.mark.parametrize(
    "bad",
    [
        openai_reply("I think it is a red block."),  # not JSON
        openai_reply('{"label": "Red block"}'),  # JSON in the wrong schema
        Reply(200, {"id": "x", "choices": []}),  # empty choices list
        Reply(200, {"unexpected": True}),  # not a chat completion at all
    ],
)
def test_unusable_answers_are_asked_again_then_unknown_with_a_warning(
    tmp_path: Path, bad: Reply, caplog: pytest.LogCaptureFixture
) -> None:
    rgb, _ = blocks_image()
    with FakeServer(sequence(bad)) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path, parse_attempts="2"))
        ann.setup()
        with caplog.at_level(logging.WARNING, logger="plantorv"):
            out = ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    assert out[0].tag == UNKNOWN_TAG and out[0].confidence == 0.0
    assert len(srv.requests) == 2  # asked twice (parse_attempts)
    assert any("not the expected JSON" in r.message for r in caplog.records)
    assert not list((tmp_path / "cache").rglob("*.json"))  # failures are not cached


def test_bad_answer_then_good_answer(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(sequence(openai_reply("{broken"), openai_reply('{"tag": "green block"}'))) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path))
        ann.setup()
        out = ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    assert out[0].tag == "Green block" and out[0].description == ""


def test_transient_faults_are_retried_transparently(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    script = sequence(Reply(429, {}, {"Retry-After": "0"}), Reply(500, {}), Reply(502, {}),
                      then=openai_reply('{"tag": "Blue block", "description": "d"}'))
    with FakeServer(script) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path, max_retries="3"))
        ann.setup()
        out = ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    assert out[0].tag == "Blue block" and len(srv.requests) == 4


def test_cache_second_run_makes_zero_requests(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    ctx = make_ctx(rgb, LABELS)
    with FakeServer(vlm("openai")) as srv:  # type: ignore[arg-type]
        ann = OpenAIAnnotator(options(srv.url, tmp_path))
        ann.setup()
        first = ann.annotate(ctx, segments())
        ann.close()
        n = len(srv.requests)
        ann2 = OpenAIAnnotator(options(srv.url, tmp_path))
        ann2.setup()
        second = ann2.annotate(ctx, segments())
        assert len(srv.requests) == n == 3
        assert second == first
        # another label list is another question
        ann2.annotate(make_ctx(rgb, (*LABELS, "Yellow block")), segments()[:1])
        assert len(srv.requests) == 4
    files = list((tmp_path / "cache").rglob("*.json"))
    assert len(files) == 4
    for f in files:
        assert KEY not in f.read_text() and srv.url not in f.read_text()
        assert json.loads(f.read_text())["format"] == "plantorv.vlm-cache/1"


def test_interrupted_batch_resumes_without_repeating_finished_calls(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    ctx = make_ctx(rgb, LABELS)
    seen: list[str] = []
    lock = threading.Lock()

    def crashing(req: Request) -> Reply:
        c = colour_of_crop(req, "openai")
        with lock:
            seen.append(c)
        if c == "blue":
            return Reply(400, {"error": "quota exceeded"})  # not retried: the batch stops here
        return openai_reply(f'{{"tag": "{c} block"}}')

    with FakeServer(crashing) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path, **{"cache": "on"}))
        ann.setup()
        with pytest.raises(EndpointError, match="400"):
            ann.annotate(ctx, segments())
    assert sorted(seen) == ["blue", "green", "red"]
    with FakeServer(vlm("openai")) as srv2:  # type: ignore[arg-type]
        ann = OpenAIAnnotator(options(srv2.url, tmp_path))
        ann.setup()
        out = ann.annotate(ctx, segments())
        assert [colour_of_crop(r, "openai") for r in srv2.requests] == ["blue"]
    assert [a.tag for a in out] == ["Red block", "Green block", "Blue block"]


def test_cache_off_asks_every_time(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm("openai")) as srv:  # type: ignore[arg-type]
        for _ in range(2):
            ann = OpenAIAnnotator(options(srv.url, tmp_path, cache="off"))
            ann.setup()
            ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    assert len(srv.requests) == 2 and not (tmp_path / "cache").exists()


def test_cache_dir_from_environment(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm("openai")) as srv, env(PLANTORV_CACHE_DIR=str(tmp_path / "envcache")):  # type: ignore[arg-type]
        o = options(srv.url, tmp_path)
        ann = OpenAIAnnotator(o, cache_dir=None)
        ann.setup()
        ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    assert list((tmp_path / "envcache").rglob("*.json"))


def test_unreachable_endpoint_is_a_one_line_error_without_the_key(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    rgb, _ = blocks_image()
    url = f"http://127.0.0.1:{free_port()}/v1"
    ann = OpenAIAnnotator(options(url, tmp_path))
    ann.setup()
    with caplog.at_level(logging.DEBUG, logger="plantorv"), pytest.raises(EndpointError) as ei:
        ann.annotate(make_ctx(rgb, LABELS), segments())
    msg = ei.value.one_line()
    assert "unreachable" in msg and "127.0.0.1" in msg and "--endpoint" in msg
    assert KEY not in msg and all(KEY not in r.getMessage() for r in caplog.records)


def test_key_never_in_logs_or_errors_when_the_server_echoes_it(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    rgb, _ = blocks_image()
    script = sequence(Reply(500, {"error": f"bad key {KEY}"}), openai_reply(f"not json {KEY}"),
                      Reply(401, {"error": f"invalid key {KEY}"}))
    with FakeServer(script) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path, parse_attempts="1"))
        ann.setup()
        with caplog.at_level(logging.DEBUG, logger="plantorv"):
            out = ann.annotate(make_ctx(rgb, LABELS), segments()[:1])  # 500 retried, then not-JSON → unknown
            assert out[0].tag == UNKNOWN_TAG
            with pytest.raises(EndpointError) as ei:
                ann.annotate(make_ctx(rgb, ("Other",)), segments()[:1])
    assert KEY not in str(ei.value) and "401" in str(ei.value)
    assert caplog.records and all(KEY not in r.getMessage() for r in caplog.records)


def test_missing_key_env_is_a_setup_error_and_availability_reason(tmp_path: Path) -> None:
    with env(PLANTORV_TEST_KEY=None):
        ann = OpenAIAnnotator(options("http://127.0.0.1:9", tmp_path))  # construct never connects
        with pytest.raises(BackendUnavailableError, match="PLANTORV_TEST_KEY"):
            ann.setup()
    with env(OPENAI_API_KEY=None, ANTHROPIC_API_KEY=None):
        assert "OPENAI_API_KEY" in (OpenAIAnnotator.check_available() or "")
        assert "ANTHROPIC_API_KEY" in (AnthropicAnnotator.check_available() or "")
        assert registry.availability(registry.get_spec("annotator", "openai")) is not None
    with env(OPENAI_API_KEY="x"):
        assert OpenAIAnnotator.check_available() is None


def test_local_server_without_a_key(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm("openai")) as srv, env(OPENAI_API_KEY=None):  # type: ignore[arg-type]
        o = options(srv.url, tmp_path)
        ann = OpenAIAnnotator(o, api_key_env="none")
        ann.setup()
        assert ann.annotate(make_ctx(rgb, LABELS), segments()[:1])[0].tag == "Red block"
        ann2 = OpenAIAnnotator(o, api_key_env=None)  # default env unset, local endpoint: no key needed
        ann2.setup()
    assert "authorization" not in srv.requests[0].headers


def test_freeform_tags_without_a_label_list(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm("openai", '{{"tag": "  small {c}   cube ", "description": "x"}}')) as srv:  # type: ignore[arg-type]
        ann = OpenAIAnnotator(options(srv.url, tmp_path))
        ann.setup()
        out = ann.annotate(make_ctx(rgb, None), segments()[:2])
    assert [a.tag for a in out] == ["small red cube", "small green cube"]
    assert "colour" in request_text(srv.requests[0])


def test_masked_crop_greys_out_other_pixels(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(vlm("openai")) as srv:  # type: ignore[arg-type]
        ann = OpenAIAnnotator(options(srv.url, tmp_path, crop="masked"))
        ann.setup()
        ann.annotate(make_ctx(rgb, LABELS), segments()[:1])
    crop = _image(srv.requests[0], "openai", 1)
    assert (crop.reshape(-1, 3) == 128).all(axis=1).any()


def test_parsing_helpers() -> None:
    assert extract_json('```json\n{"a": 1}\n```') == {"a": 1}
    assert extract_json('Here: {"a": {"b": 2}} done') == {"a": {"b": 2}}
    assert extract_json("[1, 2]") == [1, 2]
    assert extract_json("nope") is None and extract_json(None) is None
    assert match_label("  red BLOCK. ", LABELS) == "Red block"
    assert match_label("unsure", LABELS) == UNKNOWN_TAG
    assert match_label("Unknown object", LABELS) == UNKNOWN_TAG
    assert match_label("Red", LABELS) == UNKNOWN_TAG


def test_concurrency_is_bounded(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.INFO, logger="plantorv.perception")
    rgb, _ = blocks_image()
    lock = threading.Lock()
    state = {"now": 0, "max": 0}
    release = threading.Event()

    def script(req: Request) -> Reply:
        with lock:
            state["now"] += 1
            state["max"] = max(state["max"], state["now"])
            if state["max"] >= 2:
                release.set()
        release.wait(0.5)  # hold the first calls until a second one is in flight
        with lock:
            state["now"] -= 1
        return openai_reply('{"tag": "Red block"}')

    h, w = 48, 64
    segs = []
    for i in range(7):
        m = np.zeros((h, w), bool)
        m[2 + 6 * i : 6 + 6 * i, 2 + 8 * i : 8 + 8 * i] = True
        segs.append(Segment(mask=m))
    with FakeServer(script) as srv:
        ann = OpenAIAnnotator(options(srv.url, tmp_path, cache="off"), concurrency=2)
        ann.setup()
        out = ann.annotate(make_ctx(rgb, LABELS), segs)
    assert len(out) == 7 and len(srv.requests) == 7
    assert state["max"] == 2  # parallel, but never more than the bound
    progress = [r.getMessage() for r in caplog.records if "answers in" in r.getMessage()]
    assert len(progress) == 7 and progress[-1].split(": ")[1].startswith("7/7 answers")  # a line per answer


def test_slow_vlm_past_the_timeout_is_a_one_line_error(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(sequence(Reply(200, {"choices": []}, delay_s=0.8))) as srv:
        o = options(srv.url, tmp_path, max_retries="1")
        ann = OpenAIAnnotator(o, timeout_s=0.2)
        ann.setup()
        with pytest.raises(EndpointError, match=r"timed out after 0.2 s .*gave up after 2 attempts"):
            ann.annotate(make_ctx(rgb, LABELS), segments()[:1])


def test_corrupt_cache_entry_is_asked_again(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    ctx = make_ctx(rgb, LABELS)
    with FakeServer(vlm("openai")) as srv:  # type: ignore[arg-type]
        ann = OpenAIAnnotator(options(srv.url, tmp_path))
        ann.setup()
        ann.annotate(ctx, segments()[:1])
        (entry,) = list((tmp_path / "cache").rglob("*.json"))
        entry.write_text("{truncated")
        assert ann.annotate(ctx, segments()[:1])[0].tag == "Red block"
        assert len(srv.requests) == 2
        assert json.loads(entry.read_text())["answer"]["tag"].lower() == "red block"  # repaired


def test_anthropic_answer_without_text_blocks_is_unknown(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(sequence(Reply(200, {"type": "message", "content": [{"type": "tool_use", "id": "t"}]}))) as srv:
        ann = AnthropicAnnotator(options(srv.url, tmp_path, parse_attempts="1"))
        ann.setup()
        assert ann.annotate(make_ctx(rgb, LABELS), segments()[:1])[0].tag == UNKNOWN_TAG


def test_bad_options_are_one_line_config_errors() -> None:
    from plantorv.errors import ConfigError
    from plantorv.perception.vlm.vlm_only import VlmOnlyAnnotator

    with pytest.raises(ConfigError, match="backoff_s: must be a number"):
        OpenAIAnnotator(extra={"backoff_s": "fast"})
    with pytest.raises(ConfigError, match="unknown VLM provider 'gemini'; choose one of: openai, anthropic"):
        VlmOnlyAnnotator(extra={"provider": "gemini"})
    with pytest.raises(ConfigError, match="unknown option"):
        OpenAIAnnotator(endpoint_url="x")
