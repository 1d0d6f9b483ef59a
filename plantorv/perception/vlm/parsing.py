"""Tolerant reading of VLM answers, then strict validation with pydantic.

Models wrap JSON in markdown fences, add a sentence before it, or nest the list under another key.
:func:`extract_json` strips fences and falls back to the widest ``{...}`` (then ``[...]``) span; the
pydantic models below then decide whether the answer has the right shape. Anything that fails is
``None`` — the caller asks again and finally falls back to "Unknown object".

Tag normalisation (one step, documented): a tag matches a label when they are equal after case
folding, collapsing whitespace and stripping surrounding quotes/punctuation; "unknown", "unsure",
"none", "n/a", "unknown object" map to "Unknown object". Anything else outside the closed list is
"Unknown object" (the paper's rule), never a new label.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ConfigDict, ValidationError, field_validator

from plantorv.perception.base import UNKNOWN_TAG

_FENCE = re.compile(r"```(?:[a-zA-Z0-9_-]+)?\s*(.*?)```", re.DOTALL)
UNKNOWN_ALIASES = frozenset({"unknown", "unsure", "none", "n/a", "na", "unknown object", "not sure", "?"})
BACKGROUND_WORDS = frozenset({"table", "tabletop", "desk", "wall", "walls", "floor", "background", "work surface"})
LIST_KEYS = ("objects", "detections", "items", "results")


def extract_json(text: str | None) -> Any | None:
    """The JSON value in a model's answer, or None."""
    if not text:
        return None
    candidates: list[str] = [m.group(1).strip() for m in _FENCE.finditer(text)]
    candidates.append(text.strip())
    for open_c, close_c in (("{", "}"), ("[", "]")):
        start, end = text.find(open_c), text.rfind(close_c)
        if 0 <= start < end:
            candidates.append(text[start : end + 1])
    for c in candidates:
        try:
            return json.loads(c)
        except ValueError:
            continue
    return None


def _norm(s: str) -> str:
    return " ".join(s.strip().strip("\"'`.,;:!").split()).casefold()


def match_label(tag: str, labels: Sequence[str] | None) -> str:
    """The closed-list label ``tag`` names, else :data:`UNKNOWN_TAG`. Without a list, the cleaned tag."""
    cleaned = " ".join(tag.strip().strip("\"'`").split())
    if not cleaned or _norm(cleaned) in UNKNOWN_ALIASES:
        return UNKNOWN_TAG
    if labels is None:
        return cleaned
    wanted = _norm(cleaned)
    for label in labels:
        if _norm(label) == wanted:
            return label
    return UNKNOWN_TAG


class _Lenient(BaseModel):
    model_config = ConfigDict(extra="ignore")


class AnnotationAnswer(_Lenient):
    tag: str
    description: str = ""

    @field_validator("description", mode="before")
    @classmethod
    def _desc(cls, v: Any) -> Any:
        return "" if v is None else v


class InventoryAnswer(_Lenient):
    objects: list[str]
    task_relevant: list[str] = []

    @field_validator("task_relevant", mode="before")
    @classmethod
    def _rel(cls, v: Any) -> Any:
        return [] if v is None else v


def parse_annotation(text: str | None) -> dict[str, str] | None:
    data = extract_json(text)
    if isinstance(data, list) and len(data) == 1:
        data = data[0]
    try:
        answer = AnnotationAnswer.model_validate(data)
    except ValidationError:
        return None
    return {"tag": answer.tag, "description": answer.description}


def clean_phrases(phrases: Sequence[str]) -> list[str]:
    """Strip, drop empties and background surfaces, de-duplicate case-insensitively (order kept)."""
    out: list[str] = []
    seen: set[str] = set()
    for p in phrases:
        text = " ".join(str(p).split()).strip("\"'`.,;:")
        key = text.casefold()
        if not text or key in seen or key in BACKGROUND_WORDS:
            continue
        seen.add(key)
        out.append(text)
    return out


def parse_inventory(text: str | None) -> dict[str, list[str]] | None:
    data = extract_json(text)
    if isinstance(data, list):
        data = {"objects": data}
    try:
        answer = InventoryAnswer.model_validate(data)
    except ValidationError:
        return None
    objects = clean_phrases(answer.objects)
    return {"objects": objects, "task_relevant": clean_phrases(answer.task_relevant)}


# -- VLM-only detections -------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Detection:
    tag: str
    description: str
    bbox: tuple[float, float, float, float]  # x, y, w, h in the pixels of the image the model saw
    depth_mm: float | None


def _number(v: Any) -> float | None:
    if isinstance(v, bool):
        return None
    if isinstance(v, int | float):
        f = float(v)
    elif isinstance(v, str):
        m = re.search(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", v)
        if m is None:
            return None
        f = float(m.group(0))
    else:
        return None
    return f if math.isfinite(f) else None


def _box(v: Any, width: int, height: int) -> tuple[float, float, float, float] | None:
    if isinstance(v, dict):
        v = [v.get("x"), v.get("y"), v.get("w", v.get("width")), v.get("h", v.get("height"))]
    if not isinstance(v, list | tuple) or len(v) != 4:
        return None
    nums = [_number(x) for x in v]
    if any(n is None for n in nums):
        return None
    x, y, w, h = (float(n) for n in nums if n is not None)
    if w < 0:  # a negative width means x was the right edge
        x, w = x + w, -w
    if h < 0:
        y, h = y + h, -h
    x0, y0 = min(max(x, 0.0), float(width)), min(max(y, 0.0), float(height))
    x1, y1 = min(max(x + w, 0.0), float(width)), min(max(y + h, 0.0), float(height))
    if x1 - x0 <= 0 or y1 - y0 <= 0:
        return None
    return (x0, y0, x1 - x0, y1 - y0)


def object_list(data: Any) -> list[Any] | None:
    """The detections list, accepted under objects/detections/items/results or bare."""
    if isinstance(data, list):
        return data
    if isinstance(data, dict):
        for k in LIST_KEYS:
            if isinstance(data.get(k), list):
                return list(data[k])
    return None


def parse_detections(text: str | None, width: int, height: int) -> list[dict[str, Any]] | None:
    """JSON-able detections (clamped boxes, parsed depths), or None when there is no list at all."""
    items = object_list(extract_json(text))
    if items is None:
        return None
    out: list[dict[str, Any]] = []
    for item in items:
        if not isinstance(item, dict):
            continue
        box = _box(item.get("bbox", item.get("box")), width, height)
        if box is None:
            continue
        depth = _number(item.get("depth_mm", item.get("depth")))
        out.append(
            {
                "tag": str(item.get("tag", item.get("label", "")) or ""),
                "description": str(item.get("description", "") or ""),
                "bbox": list(box),
                "depth_mm": depth if depth is not None and depth > 0 else None,
            }
        )
    return out


def detections_from_json(items: Sequence[dict[str, Any]]) -> list[Detection]:
    return [
        Detection(
            tag=str(d["tag"]),
            description=str(d.get("description", "")),
            bbox=(float(d["bbox"][0]), float(d["bbox"][1]), float(d["bbox"][2]), float(d["bbox"][3])),
            depth_mm=None if d.get("depth_mm") is None else float(d["depth_mm"]),
        )
        for d in items
    ]
