"""concept-http: VLM inventory + a local server speaking the documented segmentation contract."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.errors import BackendUnavailableError, EndpointError, PerceptionError
from plantorv.model.mask import RLEMask
from plantorv.perception.base import Segment
from plantorv.perception.segmenters.concept_http import ConceptHttpSegmenter, merge_same_concept
from tests.perception.netfixtures import (
    FakeServer,
    Reply,
    Request,
    blocks_image,
    env,
    free_port,
    make_ctx,
    openai_reply,
    options,
    request_text,
)

KEY = "sk-concept-KEY-42"


@pytest.fixture(autouse=True)
def _key() -> object:
    with env(PLANTORV_TEST_KEY=KEY):
        yield


def rle(mask: np.ndarray) -> dict[str, object]:
    return RLEMask.encode(mask).model_dump(mode="json")


def seg_server(masks_by_prompt: dict[str, list[np.ndarray]], health: int = 200) -> object:
    def script(req: Request) -> Reply:
        if req.method == "GET" and req.path == "/health":
            return Reply(health, {"status": "ok" if health == 200 else "down"})
        if req.method == "POST" and req.path == "/segment":
            img = cv2.imdecode(np.frombuffer(base64.b64decode(req.body["image"]), np.uint8), cv2.IMREAD_COLOR)
            assert img is not None and isinstance(req.body["threshold"], float)
            out = [{"prompt": p, "score": 0.9 - 0.1 * i, "rle": rle(m)}
                   for p in req.body["prompts"] for i, m in enumerate(masks_by_prompt.get(p, []))]
            return Reply(200, {"masks": out})
        return Reply(404, {"error": "no route"})

    return script


def vlm_inventory(objects: list[str]) -> object:
    text = "```json\n" + json.dumps({"objects": objects, "task_relevant": []}) + "\n```"
    return lambda req: openai_reply(text)


def seg_options(seg_url: str, vlm_url: str, tmp: Path, **extra: str) -> dict[str, object]:
    o = options(seg_url, tmp, vlm_endpoint=vlm_url, vlm_model="inv-model", vlm_api_key_env="PLANTORV_TEST_KEY", **extra)
    return {"options": o}


def test_inventory_then_segmentation_with_label_hints(tmp_path: Path) -> None:
    rgb, masks = blocks_image()
    tower_lo = np.zeros_like(masks["red"])
    tower_lo[26:30, 8:24] = True  # 2 px below the red block: same concept → merged
    far = np.zeros_like(masks["red"])
    far[40:44, 52:56] = True  # far from the red block → stays separate
    by_prompt = {"red cube": [masks["red"], tower_lo, far], "green block": [masks["green"]], "blue brick": [masks["blue"]]}
    with FakeServer(seg_server(by_prompt)) as seg, FakeServer(vlm_inventory(  # type: ignore[arg-type]
        ["red cube", "Green block", "green block", "table", "blue brick", "  "])) as vlm:  # type: ignore[arg-type]
        s = ConceptHttpSegmenter(**seg_options(seg.url, vlm.url, tmp_path))  # type: ignore[arg-type]
        s.setup()
        out = s.segment(make_ctx(rgb))
        s.close()
    prompts = seg.posts("/segment")[0].body["prompts"]
    assert prompts == ["red cube", "Green block", "blue brick"]  # de-duplicated, table dropped
    inv = request_text(vlm.requests[0])
    for rule in ("whole objects", "colour, size or shape", "position, count, relation", "walls and the floor"):
        assert rule in inv
    assert vlm.requests[0].body["model"] == "inv-model"
    assert vlm.requests[0].headers["authorization"] == f"Bearer {KEY}"
    hints = sorted(str(x.label_hint) for x in out)
    assert hints == ["blue brick", "red cube", "red cube"]  # green came back for "green block", not sent
    reds = sorted((x for x in out if x.label_hint == "red cube"), key=lambda x: -int(x.mask.sum()))
    assert reds[0].mask.sum() == masks["red"].sum() + tower_lo.sum() and reds[0].score == pytest.approx(0.9)
    assert np.array_equal(reds[1].mask, far)
    assert [r.method for r in seg.requests[:2]] == ["GET", "POST"]


def test_fixed_concepts_skip_the_vlm_and_masks_are_resized(tmp_path: Path) -> None:
    rgb, masks = blocks_image()
    small = cv2.resize(masks["green"].astype(np.uint8), (32, 24), interpolation=cv2.INTER_NEAREST).astype(bool)
    with FakeServer(seg_server({"green block": [small]})) as seg:  # type: ignore[arg-type]
        s = ConceptHttpSegmenter(options(seg.url, tmp_path, concepts="green block; red cube"))
        s.setup()
        (g,) = s.segment(make_ctx(rgb))
    assert seg.posts("/segment")[0].body["prompts"] == ["green block", "red cube"]
    assert g.mask.shape == masks["green"].shape and (g.mask == masks["green"]).mean() > 0.98


def test_merge_same_concept_rules() -> None:
    a = np.zeros((20, 40), bool)
    a[5:10, 5:10] = True
    b = np.zeros_like(a)
    b[5:10, 15:20] = True  # gap of 5 px → merged
    c = np.zeros_like(a)
    c[5:10, 26:30] = True  # gap of 6 px → not merged
    merged = merge_same_concept([Segment(a, 0.5, "x"), Segment(b, 0.7, "x"), Segment(c, 0.9, "x")])
    assert sorted(int(m.mask.sum()) for m in merged) == [20, 50]
    assert max(m.score for m in merged if m.mask.sum() == 50) == 0.7
    other = merge_same_concept([Segment(a, 1, "x"), Segment(b, 1, "y")])
    assert len(other) == 2


def test_health_failure_and_unreachable_server(tmp_path: Path) -> None:
    with FakeServer(seg_server({}, health=404)) as seg:  # type: ignore[arg-type]
        s = ConceptHttpSegmenter(options(seg.url, tmp_path, concepts="x"))
        with pytest.raises(EndpointError, match=r"segmentation server .*/health answered 404"):
            s.setup()
    s = ConceptHttpSegmenter(options(f"http://127.0.0.1:{free_port()}", tmp_path, concepts="x"))
    with pytest.raises(EndpointError, match="unreachable.*segmentation server is running"):
        s.setup()
    with env(PLANTORV_SEG_ENDPOINT=None), pytest.raises(BackendUnavailableError, match="--endpoint"):
        ConceptHttpSegmenter(options(None, tmp_path, concepts="x")).setup()
    with env(PLANTORV_SEG_ENDPOINT=None):
        assert "--endpoint" in (ConceptHttpSegmenter.check_available() or "")


@pytest.mark.parametrize(
    "answer,needle",
    [
        ({"segments": []}, "'masks' list"),
        ({"masks": [{"prompt": "x", "rle": {"size": [2, 2], "counts": [1, 1]}}]}, "mask 0"),
        ({"masks": [{"prompt": "x"}]}, "mask 0"),
    ],
)
def test_answers_off_the_contract_are_one_line_errors(tmp_path: Path, answer: dict[str, object], needle: str) -> None:
    rgb, _ = blocks_image()

    def script(req: Request) -> Reply:
        return Reply(200, {"status": "ok"}) if req.method == "GET" else Reply(200, answer)

    with FakeServer(script) as seg:
        s = ConceptHttpSegmenter(options(seg.url, tmp_path, concepts="x"))
        s.setup()
        with pytest.raises(PerceptionError) as ei:
            s.segment(make_ctx(rgb))
    assert needle in str(ei.value) and "\n" not in str(ei.value)


def test_inventory_that_is_not_json_is_a_clear_error(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(seg_server({})) as seg, FakeServer(lambda r: openai_reply("a table with stuff")) as vlm:  # type: ignore[arg-type]
        s = ConceptHttpSegmenter(**seg_options(seg.url, vlm.url, tmp_path))  # type: ignore[arg-type]
        s.setup()
        with pytest.raises(PerceptionError, match="no usable scene inventory"):
            s.segment(make_ctx(rgb))
    assert len(vlm.requests) == 2 and not seg.posts("/segment")


def test_empty_inventory_gives_no_segments(tmp_path: Path) -> None:
    rgb, _ = blocks_image()
    with FakeServer(seg_server({})) as seg, FakeServer(vlm_inventory(["table", "floor"])) as vlm:  # type: ignore[arg-type]
        s = ConceptHttpSegmenter(**seg_options(seg.url, vlm.url, tmp_path))  # type: ignore[arg-type]
        s.setup()
        assert s.segment(make_ctx(rgb)) == []
        s.segment(make_ctx(rgb))  # inventory now cached
    assert len(vlm.requests) == 1


def test_seg_endpoint_option_lets_the_inventory_share_the_annotator_vlm(tmp_path: Path) -> None:
    rgb, masks = blocks_image()
    with FakeServer(seg_server({"green block": [masks["green"]]})) as seg, FakeServer(  # type: ignore[arg-type]
        vlm_inventory(["green block"])  # type: ignore[arg-type]
    ) as vlm:
        s = ConceptHttpSegmenter(options(vlm.url, tmp_path, seg_endpoint=seg.url))
        s.setup()
        (g,) = s.segment(make_ctx(rgb))
    assert g.label_hint == "green block"
    assert vlm.requests[0].body["model"] == "test-model"  # the shared --model
    assert vlm.requests[0].headers["authorization"] == f"Bearer {KEY}"  # the shared --api-key-env
    assert seg.posts("/segment") and not vlm.posts("/segment")
