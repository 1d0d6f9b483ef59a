"""What identifies one evaluation run, and what a finished run records.

A run is one pipeline configuration over one dataset. Its results folder (``OUT/runs/<slug>/``) holds
``config.json``; a folder whose recorded configuration differs from the requested one is never mixed
with new results (the frames are reported as skipped unless ``--overwrite``).
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path
from typing import Literal

from pydantic import Field

from plantorv import __version__
from plantorv.evaluation.metrics import RunMetrics
from plantorv.model.base import Frozen

BASELINE_ANNOTATORS = ("vlm-only",)
ReferenceChoice = Literal["aruco", "ground-truth"]


class RunConfig(Frozen):
    dataset: str
    segmenter: str
    annotator: str
    depth_source: str
    depth_method: str
    labels: tuple[str, ...] | None = None
    options: dict[str, str] = Field(default_factory=dict)  # backend options that change results
    rig: str = ""  # digest of the rig used

    @property
    def baseline(self) -> bool:
        """A VLM-only run (the paper's Table I): segmentation, tags and depth all from one VLM call."""
        return self.annotator in BASELINE_ANNOTATORS

    @property
    def model(self) -> str | None:
        return self.options.get("model")

    def slug(self) -> str:
        if self.baseline:
            parts = ["only", self.annotator, self.model or ""]
        else:
            parts = [self.segmenter, self.annotator, self.model or "", self.depth_source, self.depth_method]
        text = "_".join(p for p in parts if p)
        return re.sub(r"[^A-Za-z0-9._+-]+", "-", text).strip("-") or "run"

    def differences(self, other: RunConfig) -> list[str]:
        mine, theirs = self.model_dump(), other.model_dump()
        return [k for k in mine if mine[k] != theirs.get(k)]


class SkippedFrame(Frozen):
    frame_id: int
    reason: str


class RunSummary(Frozen):
    """``summary.json`` of a run."""

    tool_version: str = __version__
    config: RunConfig
    reference: ReferenceChoice
    frames_requested: tuple[int, ...]
    frames_scored: tuple[int, ...]
    skipped: tuple[SkippedFrame, ...] = ()
    metrics: RunMetrics | None = None
    seconds: float = 0.0


def digest_text(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def digest_files(*paths: Path) -> str:
    """Content digest of input files (a re-rendered frame invalidates its cached result)."""
    h = hashlib.sha256()
    for p in paths:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]


def load_config(path: Path) -> RunConfig | None:
    try:
        return RunConfig.model_validate(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError):
        return None
