"""Hand-labelled real RGB-D frames: a folder with ``index.json`` listing frames and their instance labels.

Layout (the one of ``shared/real-frames``)::

    DIR/index.json        [{"set", "frame", "count", "count_only", "rgb", "depth", "labels", "rig", ...}]
    DIR/<frame>/rgb.png   8-bit colour
    DIR/<frame>/depth.png uint16 depth (rig units, registered to colour or not, as the rig says)
    DIR/<frame>/labels.png uint16 instance ids, 0 = background (absent when count_only)
    DIR/<frame>/rig.yaml  the rig

Paths in the index are relative to DIR. A frame marked ``count_only`` has only its object count.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from plantorv.errors import EvaluationError
from plantorv.io.framefile import load_frame
from plantorv.io.images import read_labels_image
from plantorv.io.jsonfile import read_json
from plantorv.io.rigfile import load_rig
from plantorv.model.frame import RGBDFrame

INDEX_FILE = "index.json"


@dataclass(frozen=True, slots=True)
class LabelledFrame:
    name: str
    frame: RGBDFrame
    count: int
    truth: np.ndarray | None  # (H, W) instance ids, None for a count-only frame
    object_names: tuple[str, ...] = ()


def _entry_path(root: Path, entry: dict[str, Any], key: str, where: str) -> Path:
    value = entry.get(key)
    if not isinstance(value, str) or not value:
        raise EvaluationError(f"{where}: the entry has no {key!r} path; add it to {INDEX_FILE}")
    return root / value


def index_entries(root: str | Path) -> list[dict[str, Any]]:
    """The frame entries of ``root/index.json`` (a clear error when it is missing or malformed)."""
    path = Path(root) / INDEX_FILE
    data = read_json(path, what="labelled-frames index", missing=f"point --real-frames at a folder holding {INDEX_FILE}")
    if not isinstance(data, list) or not all(isinstance(e, dict) for e in data):
        raise EvaluationError(f"{path}: expected a JSON list of frame entries")
    return data


def load_labelled(root: str | Path, entry: dict[str, Any]) -> LabelledFrame:
    """One frame of the index, with its instance labels."""
    base = Path(root)
    name = f"{entry.get('set', '')}_{entry.get('frame', '')}".strip("_") or "frame"
    rig = load_rig(_entry_path(base, entry, "rig", name))
    frame = load_frame(_entry_path(base, entry, "rgb", name), _entry_path(base, entry, "depth", name), rig)
    frame = frame.model_copy(update={"name": name})
    objects = entry.get("objects") or []
    names = tuple(str(o.get("name", "")) for o in objects if isinstance(o, dict))
    count_only = bool(entry.get("count_only", False))
    truth = None
    if not count_only:
        truth = read_labels_image(_entry_path(base, entry, "labels", name))
        c = rig.color
        if truth.shape != (c.height, c.width):
            raise EvaluationError(f"{name}: labels image is {truth.shape[1]}x{truth.shape[0]}, the colour image "
                                  f"{c.width}x{c.height}")
    count = entry.get("count")
    if not isinstance(count, int):
        count = int(len(np.unique(truth[truth > 0]))) if truth is not None else len(names)
    return LabelledFrame(name=name, frame=frame, count=int(count), truth=truth, object_names=names)
