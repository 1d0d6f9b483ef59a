"""The ArUco marker map: dictionary, marker side, world and base markers, marker id → object name.

YAML layout (``plantorv/presets/aruco-paper.yaml`` is the paper's)::

    dictionary: DICT_6X6_250        # any cv2.aruco predefined dictionary name
    marker_side_m: 0.095
    world_id: 1                     # marker that defines the world frame
    base_id: 2                      # robot base marker (optional)
    base_name: robot base
    base_is_object: true            # also a reference object (matched for recall, not localised)
    corner_refinement: edges        # edges (default) | subpix | none | contour | apriltag
    objects: {4: Wide and large blue Lego block, ...}   # or {4: {name: ..., side_m: 0.02}}
    sides_m: {4: 0.02}              # optional per-marker sides (markers shrunk to fit a small face)
    tags: {aliases: {...}, ignored: [...], localization_excluded: [...]}
    camera: {width, height, fx, fy, cx, cy, distortion_model, distortion}   # optional, else the rig's colour camera

A dataset folder may carry its own ``aruco.yaml``; it is read instead of the default map. ``names`` is
accepted as a synonym of ``objects`` and ``world_marker_id``/``base_marker_id`` of the id keys. A map
whose ids change from frame to frame (the synthetic world numbers each frame's objects from 4) lists
them under ``frames: {N: {markers: {id: {name, side_m}}}}``; :meth:`MarkerConfig.for_frame` applies them.
Informational keys (``sticker``, ``T_*`` poses, ``notes``) are accepted and ignored.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import Field, ValidationError, field_validator, model_validator

from plantorv.errors import ConfigError
from plantorv.evaluation.tags import TagRules
from plantorv.io.validation import from_validation
from plantorv.model.base import Frozen
from plantorv.model.camera import CameraIntrinsics

DEFAULT_MAP = "aruco-paper"
DATASET_MARKER_FILE = "aruco.yaml"
CornerRefinement = Literal["none", "subpix", "contour", "apriltag", "edges"]

_SYNONYMS = {
    "names": "objects",
    "id_to_name": "objects",
    "world_marker_id": "world_id",
    "base_marker_id": "base_id",
    "marker_size_m": "marker_side_m",
    "marker_length_m": "marker_side_m",
}


class FrameMarkers(Frozen):
    """The id → name map (and marker sides) of one frame."""

    objects: dict[int, str] = Field(default_factory=dict)
    sides_m: dict[int, float] = Field(default_factory=dict)


class MarkerConfig(Frozen):
    dictionary: str = "DICT_6X6_250"
    marker_side_m: float = 0.095
    world_id: int = 1
    base_id: int | None = 2
    base_name: str = "robot base"
    base_is_object: bool = False
    corner_refinement: CornerRefinement = "edges"
    objects: dict[int, str] = Field(default_factory=dict)
    sides_m: dict[int, float] = Field(default_factory=dict)
    tags: TagRules = TagRules()
    camera: CameraIntrinsics | None = None
    frames: dict[int, FrameMarkers] = Field(default_factory=dict)
    source: str = "<default>"

    @field_validator("dictionary")
    @classmethod
    def _known_dictionary(cls, v: str) -> str:
        import cv2

        name = v.strip().upper()
        if not name.startswith("DICT_"):
            name = "DICT_" + name
        if not isinstance(getattr(cv2.aruco, name, None), int):
            raise ValueError(f"unknown ArUco dictionary {v!r}; use a cv2.aruco name such as DICT_6X6_250")
        return name

    @field_validator("marker_side_m")
    @classmethod
    def _side(cls, v: float) -> float:
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"marker side must be a positive number of metres, got {v}")
        return v

    @field_validator("sides_m")
    @classmethod
    def _sides(cls, v: dict[int, float]) -> dict[int, float]:
        for k, side in v.items():
            if not math.isfinite(side) or side <= 0:
                raise ValueError(f"marker {k}: side must be a positive number of metres, got {side}")
        return v

    @model_validator(mode="after")
    def _ids_distinct(self) -> MarkerConfig:
        special = {self.world_id} | ({self.base_id} if self.base_id is not None else set())
        clash = sorted(special & set(self.objects))
        if clash:
            raise ValueError(f"marker id {clash[0]} is both a frame marker (world/base) and an object")
        if self.base_id is not None and self.base_id == self.world_id:
            raise ValueError("world_id and base_id must differ")
        empty = [i for i, n in self.objects.items() if not n.strip()]
        if empty:
            raise ValueError(f"marker id {empty[0]} has an empty object name")
        return self

    def dictionary_id(self) -> int:
        import cv2

        return int(getattr(cv2.aruco, self.dictionary))

    def for_frame(self, frame_id: int) -> MarkerConfig:
        """This map with the frame's own ids and sides, when the file lists them per frame."""
        own = self.frames.get(frame_id)
        if own is None:
            return self
        return self.model_copy(update={"objects": {**self.objects, **own.objects}, "sides_m": {**self.sides_m, **own.sides_m}})

    def side_of(self, marker_id: int) -> float:
        return self.sides_m.get(marker_id, self.marker_side_m)

    def name_of(self, marker_id: int) -> str | None:
        if self.base_is_object and marker_id == self.base_id:
            return self.base_name
        return self.objects.get(marker_id)


_INFORMATIONAL = ("sticker", "notes", "comment", "description")


def _split_objects(objects: Any, sides: dict[int, float]) -> dict[int, str]:
    if isinstance(objects, list):  # [{id: 4, name: ..., side_m: ...}] is accepted too
        objects = {int(e["id"]): e for e in objects}
    names: dict[int, str] = {}
    for k, e in dict(objects).items():
        if isinstance(e, dict):
            if e.get("name") is None:
                continue  # a marker without an object (world/base) carries no name
            names[int(k)] = str(e["name"])
            if e.get("side_m") is not None:
                sides[int(k)] = float(e["side_m"])
        else:
            names[int(k)] = str(e)
    return names


def _normalise_keys(data: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in data.items():
        if k in _INFORMATIONAL or k.startswith("T_"):
            continue
        out[_SYNONYMS.get(k, k)] = v
    frames = out.get("frames")
    if isinstance(frames, dict):
        try:
            per: dict[int, dict[str, Any]] = {}
            for n, f in frames.items():
                sides: dict[int, float] = {}
                entries = (f or {}).get("markers", (f or {}).get("objects", {})) if isinstance(f, dict) else {}
                per[int(n)] = {"objects": _split_objects(entries or {}, sides), "sides_m": sides}
            out["frames"] = per
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ConfigError("frames entries need integer frame numbers and marker ids with a 'name'", field="frames") from exc
    objects = out.get("objects")
    try:
        if objects is not None:
            sides = {int(k): float(v) for k, v in dict(out.get("sides_m") or {}).items()}
            out["objects"] = _split_objects(objects, sides)
            if sides:
                out["sides_m"] = sides
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError("object entries need an integer id and a 'name'", field="objects") from exc
    return out


def parse_marker_config(text: str, source: str = "<aruco>", base: MarkerConfig | None = None) -> MarkerConfig:
    """Parse a marker map; keys absent from the file keep the values of ``base`` (else the defaults)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"not valid YAML: {' '.join(str(exc).split())}", source=source) from exc
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError("expected a mapping at the top level", source=source)
    fields = _normalise_keys(data)
    unknown = sorted(set(fields) - set(MarkerConfig.model_fields) - {"source"})
    if unknown:
        raise ConfigError(f"unknown key {unknown[0]!r}; keys: {', '.join(sorted(MarkerConfig.model_fields))}", source=source)
    merged: dict[str, Any] = base.model_dump(exclude={"source"}) if base is not None else {}
    merged.update(fields)
    merged["source"] = source
    try:
        return MarkerConfig.model_validate(merged)
    except ValidationError as exc:
        raise from_validation(exc, source, ConfigError) from exc


def preset_marker_maps() -> list[str]:
    files = resources.files("plantorv.presets")
    return sorted(p.name.removesuffix(".yaml") for p in files.iterdir() if p.name.startswith("aruco-"))


def load_marker_config(spec: str | Path = DEFAULT_MAP, base: MarkerConfig | None = None) -> MarkerConfig:
    """A marker map from a YAML path or a shipped preset name (``aruco-paper``)."""
    path = Path(spec)
    if not path.exists():
        name = str(spec)
        if name in preset_marker_maps():
            text = resources.files("plantorv.presets").joinpath(f"{name}.yaml").read_text(encoding="utf-8")
            return parse_marker_config(text, source=f"preset:{name}", base=base)
        raise ConfigError(f"marker map not found; give a YAML file or a preset ({', '.join(preset_marker_maps())})", source=spec)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read marker map: {exc}", source=spec) from exc
    return parse_marker_config(text, source=str(path), base=base)


def marker_config_for_dataset(dataset: str | Path, override: str | Path | None = None) -> MarkerConfig:
    """The marker map for a dataset: ``override`` if given, else ``DATASET/aruco.yaml``, else the paper's."""
    if override is not None:
        return load_marker_config(override)
    local = Path(dataset) / DATASET_MARKER_FILE
    if local.is_file():
        # A dataset's own file describes its markers completely; unspecified keys take plain defaults.
        return load_marker_config(local)
    return load_marker_config(DEFAULT_MAP)
