"""Reference annotations of one frame: what the metrics compare a scene against.

One JSON file per frame, named by the frame id (``ref_<N>.json``), never by list position. A reference
comes from the ArUco markers of the frame (the paper's ground truth) or from the synthetic world's exact
ground truth. ``ref_px`` is the pixel the position error uses (ArUco: centre of the tag-corner box, as in
the paper; ground truth: the top-face centre) and ``depth_mm`` the axial depth of that point.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import ValidationError, field_validator

from plantorv.errors import ReferenceFileError
from plantorv.io.atomic import write_text_atomic
from plantorv.io.jsonfile import read_json
from plantorv.io.validation import from_validation
from plantorv.model.base import Frozen, Vec2
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.scene import ImageSize
from plantorv.model.transform import Transform

REFERENCE_SCHEMA = "plantorv.reference/1"
ReferenceKind = Literal["aruco", "ground-truth"]


class ReferenceObject(Frozen):
    name: str
    marker_id: int | None = None
    ref_px: Vec2
    depth_mm: float | None = None
    center_px: Vec2 | None = None  # ArUco: the projected marker centre (the tag-box centre is ref_px)
    bbox_from_tag_px: tuple[float, float, float, float] | None = None  # [x_min, y_min, w, h]
    tag_corners_px: tuple[Vec2, Vec2, Vec2, Vec2] | None = None
    T_camera_object: Transform | None = None  # noqa: N815
    T_world_object: Transform | None = None  # noqa: N815
    reprojection_px: float | None = None  # RMS corner reprojection error of the marker pose

    @field_validator("depth_mm")
    @classmethod
    def _depth(cls, v: float | None) -> float | None:
        if v is not None and (not math.isfinite(v) or v <= 0):
            return None
        return v


class RobotReference(Frozen):
    marker_id: int
    frame_name: str
    T_camera_robot: Transform  # noqa: N815
    T_world_robot: Transform | None = None  # noqa: N815


class FrameReference(Frozen):
    schema_version: str = REFERENCE_SCHEMA
    frame_id: int
    kind: ReferenceKind
    image: str = ""
    image_size: ImageSize
    camera: CameraIntrinsics | None = None
    world_marker_id: int | None = None
    T_camera_world: Transform | None = None  # noqa: N815
    robot: RobotReference | None = None
    objects: tuple[ReferenceObject, ...] = ()
    notes: tuple[str, ...] = ()  # unknown or duplicated markers, ...
    input_digest: str | None = None  # of the marker image / ground-truth file and the settings used

    @field_validator("schema_version")
    @classmethod
    def _version(cls, v: str) -> str:
        if v != REFERENCE_SCHEMA:
            raise ValueError(f"unsupported reference schema {v!r}; this plantorv reads {REFERENCE_SCHEMA!r}")
        return v

    def names(self) -> list[str]:
        return [o.name for o in self.objects]


def reference_filename(frame_id: int) -> str:
    return f"ref_{frame_id}.json"


def save_reference(ref: FrameReference, folder: str | Path) -> Path:
    return write_text_atomic(Path(folder) / reference_filename(ref.frame_id), ref.model_dump_json(indent=2) + "\n")


def load_reference(path: str | Path) -> FrameReference:
    data = read_json(path, what="reference file", error=ReferenceFileError)
    try:
        return FrameReference.model_validate(data)
    except ValidationError as exc:
        raise from_validation(exc, str(path), ReferenceFileError) from exc
