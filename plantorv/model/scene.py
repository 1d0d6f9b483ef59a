"""The scene file: the grounded object set perception produces and every later layer reads.

JSON with a top-level ``objects`` list. Pixel values are in the colour image; ``depth_mm`` is axial
(camera z) depth in millimetres; positions are metres in the colour-camera frame and, when the rig
knows ``T_base_camera``, in the robot base frame.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any

from pydantic import Field, field_validator, model_validator

from plantorv import __version__
from plantorv.model.base import Frozen, Vec2, Vec3
from plantorv.model.mask import RLEMask
from plantorv.model.rig import RGBDRig

SCHEMA_VERSION = "plantorv.scene/1"

# How a depth value was obtained (the paper's association variants, plus where it came from).
DEPTH_METHODS = (
    "mask-median",
    "bbox-center",
    "bbox-center-fallback",  # mask-median found no valid depth and fell back to the bbox centre
    "vlm",  # the VLM-only baseline's estimate
    "ground-truth",  # the synthetic world's exact value
    "none",
)


def _finite_tuple(v: tuple[float, ...] | None, what: str) -> tuple[float, ...] | None:
    if v is not None and not all(math.isfinite(x) for x in v):
        raise ValueError(f"{what} has non-finite values (NaN or inf)")
    return v


class ObjectAttributes(Frozen):
    """Semantic attributes used by the knowledge layer."""

    color: str | None = None
    shape: str | None = None  # block, tray, cylinder, box, ...
    size_class: str | None = None  # small, large


class Plane(Frozen):
    """A plane n·p + d = 0 in the colour-camera frame, n a unit normal pointing to the camera."""

    normal: Vec3
    d: float


class SceneObject(Frozen):
    id: str = Field(min_length=1)
    tag: str
    description: str = ""
    attributes: ObjectAttributes = ObjectAttributes()
    bbox: tuple[int, int, int, int]  # x, y, w, h in colour pixels
    centroid_px: Vec2  # [u, v]
    depth_mm: float | None = None
    depth_method: str = "none"
    depth_spread_mm: float | None = None  # MAD of the valid depths under the mask
    position_camera_m: Vec3 | None = None
    position_base_m: Vec3 | None = None
    size_m: Vec3 | None = None  # extent along base (or camera) x, y, z
    # Sides (long, short) of the object's own footprint rectangle, when known: size_m of a turned object
    # is its axis-aligned box, whose sides overstate the width a gripper has to close around.
    footprint_m: Vec2 | None = None
    # Yaw (rotation about base z, radians) of the footprint rectangle's long side, when the rig knows
    # T_base_camera: the object's orientation for the gripper, measured on its points, not its silhouette.
    footprint_yaw_rad: float | None = None
    # Whether the footprint's (long, short) extent was cut short by a taller object in front of it: the
    # object may reach further on that side than measured, so the fingers close across it only as a last resort.
    footprint_cut: tuple[bool, bool] = (False, False)
    grasp_px: Vec2 | None = None  # centre of the top surface (tray: of its floor)
    grasp_depth_mm: float | None = None
    confidence: float = Field(default=1.0, ge=0.0, le=1.0)
    label_hint: str | None = None  # e.g. the concept phrase a segmenter returned this mask for
    mask: RLEMask | None = None

    @field_validator("bbox")
    @classmethod
    def _bbox(cls, v: tuple[int, int, int, int]) -> tuple[int, int, int, int]:
        if v[2] < 0 or v[3] < 0:
            raise ValueError(f"bbox width and height must be non-negative, got {list(v)}")
        return v

    @field_validator("depth_method")
    @classmethod
    def _method(cls, v: str) -> str:
        if v not in DEPTH_METHODS:
            raise ValueError(f"unknown depth method {v!r}; one of {', '.join(DEPTH_METHODS)}")
        return v

    @field_validator("depth_mm", "grasp_depth_mm", "depth_spread_mm")
    @classmethod
    def _depth(cls, v: float | None) -> float | None:
        if v is not None and (not math.isfinite(v) or v < 0):
            raise ValueError(f"depth must be null or a non-negative finite number, got {v}")
        return v

    @field_validator("centroid_px", "grasp_px", "position_camera_m", "position_base_m", "size_m", "footprint_m")
    @classmethod
    def _finite(cls, v: Any, info: Any) -> Any:
        return _finite_tuple(v, info.field_name)

    @property
    def bbox_center(self) -> Vec2:
        x, y, w, h = self.bbox
        return (x + w / 2.0, y + h / 2.0)


class Provenance(Frozen):
    tool: str = "plantorv"
    version: str = __version__
    created: str = Field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    source: str = ""  # file paths or "sim:<scene>"
    segmenter: str | None = None
    annotator: str | None = None
    depth_source: str | None = None
    depth_method: str | None = None
    labels: tuple[str, ...] | None = None
    notes: tuple[str, ...] = ()


class ImageSize(Frozen):
    width: int = Field(gt=0)
    height: int = Field(gt=0)


class Scene(Frozen):
    schema_version: str = SCHEMA_VERSION
    image_size: ImageSize
    depth_size: ImageSize | None = None
    rig: RGBDRig | None = None
    support_plane: Plane | None = None
    objects: tuple[SceneObject, ...] = ()
    provenance: Provenance = Provenance()

    @field_validator("schema_version")
    @classmethod
    def _version(cls, v: str) -> str:
        if v != SCHEMA_VERSION:
            raise ValueError(f"unsupported scene schema version {v!r}; this plantorv reads {SCHEMA_VERSION!r}")
        return v

    @model_validator(mode="after")
    def _unique_ids(self) -> Scene:
        seen: set[str] = set()
        for o in self.objects:
            if o.id in seen:
                raise ValueError(f"duplicate object id {o.id!r}")
            seen.add(o.id)
            if o.mask is not None and o.mask.size != (self.image_size.height, self.image_size.width):
                raise ValueError(
                    f"object {o.id!r}: mask is {o.mask.size[1]}x{o.mask.size[0]}, "
                    f"image is {self.image_size.width}x{self.image_size.height}"
                )
        return self

    def get(self, object_id: str) -> SceneObject:
        for o in self.objects:
            if o.id == object_id:
                return o
        raise KeyError(object_id)

    def summary(self) -> str:
        """A few lines a person can read: one per object."""
        lines = [f"{len(self.objects)} objects ({self.image_size.width}x{self.image_size.height})"]
        for o in self.objects:
            depth = f"{o.depth_mm:.0f} mm" if o.depth_mm is not None else "no depth"
            pos = ""
            if o.position_base_m is not None:
                pos = " base=({:.3f}, {:.3f}, {:.3f}) m".format(*o.position_base_m)
            lines.append(f"  {o.id:<8} {o.tag:<28} px=({o.centroid_px[0]:.0f}, {o.centroid_px[1]:.0f}) {depth}{pos}")
        return "\n".join(lines)
