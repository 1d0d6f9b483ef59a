"""The synthetic world's ground truth (``ground_truth/gt_dataset_<N>.json``) as a :class:`FrameReference`.

Each ground-truth object gives its tag, the pixel of its top-face centre and the axial depth of that
point in millimetres — the same point an ArUco sticker on the top face marks — so both kinds of
reference are scored identically. Key names are read tolerantly (``tag``/``name``,
``top_center_px``/``top_face_center_px``/``top_px``, ``top_depth_mm``/``top_face_depth_mm``/``depth_mm``),
because the file is also meant to be written by other tools.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from plantorv.errors import ReferenceFileError
from plantorv.evaluation.reference import FrameReference, ReferenceObject
from plantorv.io.jsonfile import read_json
from plantorv.model.scene import ImageSize
from plantorv.model.transform import Transform

_TAG_KEYS = ("tag", "name", "label")
_PX_KEYS = ("top_center_px", "top_face_center_px", "top_face_px", "top_px", "grasp_px", "center_px")
_DEPTH_KEYS = ("top_depth_mm", "top_face_depth_mm", "top_center_depth_mm", "grasp_depth_mm", "depth_mm")
_POSE_KEYS = ("T_camera_object", "pose_camera", "T_color_object")
_WORLD_POSE_KEYS = ("T_base_object", "T_world_object", "pose_base", "pose")


def _first(d: dict[str, Any], keys: Sequence[str]) -> Any:
    for k in keys:
        if k in d and d[k] is not None:
            return d[k]
    return None


def _pair(v: Any) -> tuple[float, float] | None:
    if isinstance(v, dict):
        v = [v.get("u", v.get("x")), v.get("v", v.get("y"))]
    try:
        a = [float(x) for x in v]
    except (TypeError, ValueError):
        return None
    return (a[0], a[1]) if len(a) == 2 and all(math.isfinite(x) for x in a) else None


def _transform(v: Any) -> Transform | None:
    if v is None:
        return None
    try:
        if isinstance(v, dict):
            return Transform(rotation=v["rotation"], translation_m=v["translation_m"])
        m = np.asarray(v, dtype=float)
        return Transform.from_matrix(m) if m.shape == (4, 4) else None
    except (KeyError, TypeError, ValueError):
        return None


def reference_from_ground_truth(data: Any, frame_id: int, source: str = "<ground truth>") -> FrameReference:
    if not isinstance(data, dict) or not isinstance(data.get("objects"), list):
        raise ReferenceFileError("expected a JSON object with an 'objects' list", source=source)
    size = data.get("image_size") or {}
    width = size.get("width") if isinstance(size, dict) else None
    height = size.get("height") if isinstance(size, dict) else None
    if isinstance(size, list | tuple) and len(size) == 2:
        width, height = size
    rig = data.get("rig")
    if width is None and isinstance(rig, dict) and isinstance(rig.get("color"), dict):
        width, height = rig["color"].get("width"), rig["color"].get("height")
    objects: list[ReferenceObject] = []
    for i, o in enumerate(data["objects"]):
        if not isinstance(o, dict):
            raise ReferenceFileError("object entry is not a mapping", source=source, field=f"objects[{i}]")
        # Only what the camera sees can be a reference: a held object or one hidden entirely is not.
        if o.get("visible") is False or o.get("held") is True or o.get("visible_px") == 0:
            continue
        tag = _first(o, _TAG_KEYS)
        px = _pair(_first(o, _PX_KEYS))
        if tag is None or px is None:
            what = "tag" if tag is None else "top-face centre pixel"
            raise ReferenceFileError(f"{what} is missing", source=source, field=f"objects[{i}]")
        depth = _first(o, _DEPTH_KEYS)
        objects.append(
            ReferenceObject(
                name=str(tag),
                marker_id=o.get("marker_id") if isinstance(o.get("marker_id"), int) else None,
                ref_px=px,
                depth_mm=float(depth) if isinstance(depth, int | float) else None,
                T_camera_object=_transform(_first(o, _POSE_KEYS)),
                T_world_object=_transform(_first(o, _WORLD_POSE_KEYS)),
            )
        )
    return FrameReference(
        frame_id=frame_id,
        kind="ground-truth",
        image=source,
        image_size=ImageSize(width=int(width or 1), height=int(height or 1)),
        objects=tuple(objects),
    )


def load_ground_truth(path: str | Path, frame_id: int) -> FrameReference:
    data = read_json(path, what="ground-truth file", error=ReferenceFileError,
                     missing="ground-truth file not found (only synthetic datasets have one)")
    return reference_from_ground_truth(data, frame_id, source=str(path))
