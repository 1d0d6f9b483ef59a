"""vlm-only baseline: one call per frame, 768-px downscale, tolerant parsing, SceneObjects with VLM depth."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from plantorv.errors import PerceptionError
from plantorv.model.transform import Transform
from plantorv.perception.base import UNKNOWN_TAG
from plantorv.perception.vlm.parsing import parse_detections
from plantorv.perception.vlm.vlm_only import VlmOnlyAnnotator
from tests.perception.netfixtures import (
    FakeServer,
    Reply,
    Request,
    anthropic_reply,
    env,
    make_ctx,
    openai_reply,
    options,
    request_text,
)

KEY = "sk-vlm-only-KEY-999"
LABELS = ("Red block", "Blue tray")


@pytest.fixture(autouse=True)
def _key() -> object:
    with env(PLANTORV_TEST_KEY=KEY):
        yield


def sent_image(req: Request) -> np.ndarray:
    content = req.body["messages"][0]["content"]
    part = next(p for p in content if p["type"] in ("image_url", "image"))
    b64 = part["image_url"]["url"].split(",", 1)[1] if part["type"] == "image_url" else part["source"]["data"]
    return cv2.imdecode(np.frombuffer(base64.b64decode(b64), np.uint8), cv2.IMREAD_COLOR)


ANSWER = {
    "detections": [  # accepted instead of "objects"
        {"tag": "red BLOCK", "description": "left", "bbox": [100, 50, 80, 40], "depth_mm": "850 mm"},
        {"tag": "Blue tray", "description": "right", "bbox": [500, 300, -100, 60], "depth_mm": -3},  # flipped w, bad depth
        {"tag": "Dragon", "bbox": [10, 10, 0, 20], "depth_mm": 500},  # zero area: dropped
        {"tag": "Dragon", "bbox": [1300, 700, 500, 500], "depth_mm": 700},  # clamped to the image
        "garbage",
    ]
}


@pytest.mark.parametrize("provider", ["openai", "anthropic"])
def test_one_call_downscaled_and_mapped_back(tmp_path: Path, provider: str) -> None:
    h, w = 900, 1600  # shortest side 900 → 768 (scale 0.8533)
    rgb = np.zeros((h, w, 3), np.uint8)
    reply = openai_reply if provider == "openai" else anthropic_reply
    text = "```json\n" + json.dumps(ANSWER) + "\n```"
    with FakeServer(lambda r: reply(text)) as srv:
        ann = VlmOnlyAnnotator(options(srv.url, tmp_path, provider=provider))
        ann.setup()
        ctx = make_ctx(rgb, LABELS)
        objs = ann.perceive_frame(ctx)
        ann.close()
    assert len(srv.requests) == 1
    small = sent_image(srv.requests[0])
    assert min(small.shape[:2]) == 768 and small.shape[1] == round(1600 * 768 / 900)
    prompt = request_text(srv.requests[0])
    assert f"{small.shape[1]} pixels wide and 768 pixels high" in prompt and '"Blue tray"' in prompt
    assert ("/chat/completions" if provider == "openai" else "/v1/messages") == srv.requests[0].path
    s = 768 / 900
    assert [o.tag for o in objs] == ["Red block", "Blue tray", UNKNOWN_TAG]
    red, tray, dragon = objs
    assert np.allclose(red.bbox, (100 / s, 50 / s, 80 / s, 40 / s), atol=1.01)
    assert red.depth_mm == 850.0 and red.depth_method == "vlm"
    assert red.centroid_px == pytest.approx(((100 + 40) / s, (50 + 20) / s))
    assert red.position_camera_m is not None and red.position_camera_m[2] == pytest.approx(0.85)
    assert np.allclose(tray.bbox[:2], (400 / s, 300 / s), atol=1.01) and tray.depth_mm is None
    assert tray.depth_method == "none" and tray.position_camera_m is None
    x, y, bw, bh = dragon.bbox
    assert x + bw <= w + 1 and y + bh <= h + 1 and dragon.depth_mm == 700.0
    assert objs[0].id != objs[1].id


def test_base_frame_position_when_the_rig_knows_it(tmp_path: Path) -> None:
    rgb = np.zeros((48, 64, 3), np.uint8)
    ctx = make_ctx(rgb, LABELS)
    rig = ctx.frame.rig.with_base(Transform.from_rt(np.eye(3), np.array([1.0, 0.0, 0.0])))
    ctx = type(ctx)(frame=ctx.frame.model_copy(update={"rig": rig}), depth_m=ctx.depth_m,
                    points_camera=ctx.points_camera, labels=LABELS)
    text = json.dumps({"objects": [{"tag": "Red block", "bbox": [32, 24, 2, 2], "depth_mm": 1000}]})
    with FakeServer(lambda r: openai_reply(text)) as srv:
        ann = VlmOnlyAnnotator(options(srv.url, tmp_path))
        ann.setup()
        (obj,) = ann.perceive_frame(ctx)
    assert obj.position_camera_m == pytest.approx((0.01, 0.01, 1.0))
    assert obj.position_base_m == pytest.approx((1.01, 0.01, 1.0))


def test_unusable_answer_gives_no_objects_and_the_hook_is_declared(tmp_path: Path) -> None:
    rgb = np.zeros((48, 64, 3), np.uint8)
    with FakeServer(lambda r: Reply(200, {"choices": []})) as srv:
        ann = VlmOnlyAnnotator(options(srv.url, tmp_path))
        ann.setup()
        assert ann.perceive_frame(make_ctx(rgb, LABELS)) == []
    assert VlmOnlyAnnotator.replaces_segmentation is True
    with pytest.raises(PerceptionError, match="perceive_frame"):
        ann.annotate(make_ctx(rgb, LABELS), [])


def test_parse_detections_rules() -> None:
    assert parse_detections("no json here", 100, 100) is None
    assert parse_detections('{"something": 1}', 100, 100) is None
    out = parse_detections('[{"tag": "a", "bbox": {"x": 5, "y": 5, "w": 10, "h": 10}, "depth_mm": "0"}]', 100, 100)
    assert out == [{"tag": "a", "description": "", "bbox": [5.0, 5.0, 10.0, 10.0], "depth_mm": None}]
    items = parse_detections('{"results": [{"tag": "b", "bbox": [90, 90, 50, 50], "depth_mm": 12.5}]}', 100, 100)
    assert items is not None and items[0]["bbox"] == [90.0, 90.0, 10.0, 10.0] and items[0]["depth_mm"] == 12.5
    items = parse_detections('{"items": [{"tag": "c", "bbox": [1, 2, "x", 4]}, {"tag": "d", "bbox": [-5, -5, 3, 3]}]}', 10, 10)
    assert items == []
