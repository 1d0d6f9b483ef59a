"""Scene JSON files: load with field-level errors, save atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from plantorv.errors import SceneFileError
from plantorv.io.atomic import write_text_atomic
from plantorv.io.jsonfile import read_json
from plantorv.io.validation import from_validation
from plantorv.model.scene import Scene


def scene_from_dict(data: Any, source: str = "<scene>") -> Scene:
    if not isinstance(data, dict):
        raise SceneFileError("expected a JSON object at the top level", source=source)
    if "objects" not in data:
        raise SceneFileError("required field is missing", source=source, field="objects")
    try:
        return Scene.model_validate(data)
    except ValidationError as exc:
        raise from_validation(exc, source, SceneFileError) from exc


def load_scene(path: str | Path) -> Scene:
    data = read_json(path, what="scene file", error=SceneFileError,
                     missing="scene file not found; write one with `plantorv perceive -o FILE`")
    return scene_from_dict(data, source=str(path))


def scene_to_json(scene: Scene) -> str:
    return scene.model_dump_json(indent=2)


def save_scene(scene: Scene, path: str | Path) -> Path:
    """Write the scene; the file appears only once it is complete."""
    return write_text_atomic(path, scene_to_json(scene) + "\n")


def scene_json_schema() -> dict[str, Any]:
    schema = Scene.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "plantorv scene file"
    return schema
