"""Read a camera rig from YAML: plantorv's own layout, a ROS ``camera_info`` file or OpenCV FileStorage.

plantorv layout (extra keys allowed)::

    color: {width, height, fx, fy, cx, cy, distortion_model, distortion}   # distortion optional
    depth: {width, height, fx, fy, cx, cy, distortion_model, distortion, unit_m}
    depth_to_color: {rotation: 3x3 rows, translation_m: [x, y, z]}          # p_color = R p_depth + t
    T_base_camera: {rotation: 3x3 rows, translation_m: [x, y, z]}           # optional

``depth`` and ``depth_to_color`` may be omitted for depth already registered to colour. A ROS or OpenCV
file describes a single camera, so it gives a registered rig. A name without a path that matches a
shipped preset (``femto-mega``) loads the preset.
"""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from pydantic import ValidationError

from plantorv.errors import RigError
from plantorv.io.validation import from_validation
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform

_CAMERA_KEYS = ("width", "height", "fx", "fy", "cx", "cy", "distortion_model", "distortion")


def preset_names() -> list[str]:
    files = resources.files("plantorv.presets")
    # aruco-*.yaml are marker maps (plantorv.evaluation.markers), not rigs.
    return sorted(p.name.removesuffix(".yaml") for p in files.iterdir()
                  if p.name.endswith(".yaml") and not p.name.startswith("aruco-"))


def load_rig(spec: str | Path) -> RGBDRig:
    """Load a rig from a file path or a preset name."""
    path = Path(spec)
    if not path.exists():
        name = str(spec)
        if name in preset_names():
            text = resources.files("plantorv.presets").joinpath(f"{name}.yaml").read_text(encoding="utf-8")
            return parse_rig(text, source=f"preset:{name}")
        hint = f"; presets: {', '.join(preset_names())}" if "/" not in name else ""
        raise RigError(f"rig file not found{hint}", source=spec)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RigError(f"cannot read rig file: {exc}", source=spec) from exc
    return parse_rig(text, source=str(spec), default_name=path.stem)


def parse_rig(text: str, source: str = "<rig>", default_name: str = "rig") -> RGBDRig:
    if text.lstrip().startswith("%YAML:1") or "!!opencv-matrix" in text:
        return _parse_opencv(text, source, default_name)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise RigError(f"not valid YAML: {' '.join(str(exc).split())}", source=source) from exc
    if not isinstance(data, dict):
        raise RigError("expected a mapping at the top level", source=source)
    if "color" in data:
        return _parse_plantorv(data, source, default_name)
    if "camera_matrix" in data or "k" in data or "K" in data:
        return _parse_ros(data, source, default_name)
    raise RigError(
        "unrecognised rig layout: expected a 'color' section (plantorv), 'camera_matrix' (ROS camera_info) "
        "or an OpenCV FileStorage file",
        source=source,
    )


_TOP_KEYS = ("name", "notes", "description", "color", "depth", "depth_to_color", "unit_m", "T_base_camera")
_TRANSFORM_KEYS = ("rotation", "translation_m")
_SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "color": _CAMERA_KEYS, "depth": (*_CAMERA_KEYS, "unit_m"),
    "depth_to_color": _TRANSFORM_KEYS, "T_base_camera": _TRANSFORM_KEYS,
}


def _check_keys(data: dict[str, Any], source: str) -> None:
    """A misspelt key (``T_base_camerra``) would silently drop what it holds: refuse it, naming the
    nearest known key. Keys starting ``x_`` are the user's own and are kept out of the check."""
    import difflib

    def check(keys: Any, known: tuple[str, ...], where: str) -> None:
        for key in keys:
            if isinstance(key, str) and (key in known or key.startswith("x_")):
                continue
            near = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
            hint = f"did you mean {near[0]!r}?" if near else f"known keys: {', '.join(known)}"
            raise RigError(f"unknown key {key!r}{where}; {hint} (prefix your own keys with x_)", source=source)

    check(data, _TOP_KEYS, "")
    for section, known in _SECTION_KEYS.items():
        if isinstance(data.get(section), dict):
            check(data[section], known, f" in {section}")


def _require_mapping(data: dict[str, Any], key: str, source: str) -> dict[str, Any]:
    section = data.get(key)
    if not isinstance(section, dict):
        what = "is missing" if section is None else "must be a mapping"
        raise RigError(what, source=source, field=key)
    return section


def _camera(section: dict[str, Any], source: str, field: str) -> CameraIntrinsics:
    values = {k: section[k] for k in _CAMERA_KEYS if k in section}
    values.setdefault("distortion_model", "none" if not section.get("distortion") else "plumb_bob")
    if values.get("distortion") is None:
        values["distortion"] = ()
    if values["distortion_model"] == "plumb_bob" and len(values["distortion"]) > 5:
        values["distortion_model"] = "rational_polynomial"
    try:
        return CameraIntrinsics(**values)
    except ValidationError as exc:
        raise from_validation(exc, source, RigError, prefix=field) from exc
    except TypeError as exc:
        raise RigError(f"wrong type: {exc}", source=source, field=field) from exc


def _transform(section: dict[str, Any], source: str, field: str) -> Transform:
    try:
        return Transform(
            rotation=section.get("rotation", ((1, 0, 0), (0, 1, 0), (0, 0, 1))),
            translation_m=section.get("translation_m", (0.0, 0.0, 0.0)),
        )
    except ValidationError as exc:
        raise from_validation(exc, source, RigError, prefix=field) from exc


def _parse_plantorv(data: dict[str, Any], source: str, default_name: str) -> RGBDRig:
    _check_keys(data, source)
    color = _camera(_require_mapping(data, "color", source), source, "color")
    depth = None
    t_color_depth = None
    unit = 0.001
    if data.get("depth") is not None:
        dsec = _require_mapping(data, "depth", source)
        depth = _camera(dsec, source, "depth")
        unit = dsec.get("unit_m", unit)
        t_color_depth = _transform(_require_mapping(data, "depth_to_color", source), source, "depth_to_color")
    elif "unit_m" in data:
        unit = data["unit_m"]
    t_base = None
    if data.get("T_base_camera") is not None:
        t_base = _transform(_require_mapping(data, "T_base_camera", source), source, "T_base_camera")
    try:
        return RGBDRig(
            name=str(data.get("name", default_name)),
            color=color,
            depth=depth,
            T_color_depth=t_color_depth,
            depth_unit_m=unit,
            T_base_camera=t_base,
        )
    except ValidationError as exc:
        raise from_validation(exc, source, RigError) from exc


def _matrix_data(value: Any) -> list[float] | None:
    if value is None:
        return None
    if isinstance(value, dict):
        value = value.get("data")
    if value is None:
        return None
    return [float(x) for x in np.asarray(value, dtype=float).ravel()]


def _single_camera_rig(
    K: list[float] | None,  # noqa: N803
    dist: list[float] | None,
    model: str | None,
    width: Any,
    height: Any,
    source: str,
    name: str,
) -> RGBDRig:
    if K is None or len(K) != 9:
        raise RigError("camera matrix must have 9 entries (3x3)", source=source, field="camera_matrix")
    if width is None or height is None:
        raise RigError("image size is missing", source=source, field="image_width/image_height")
    dist = dist or []
    model = model or ("none" if not any(dist) else "plumb_bob" if len(dist) <= 5 else "rational_polynomial")
    if model in ("radtan",):
        model = "plumb_bob"
    section = {
        "width": int(width),
        "height": int(height),
        "fx": K[0],
        "fy": K[4],
        "cx": K[2],
        "cy": K[5],
        "distortion_model": model,
        "distortion": tuple(dist) if model != "none" else (),
    }
    return RGBDRig(name=name, color=_camera(section, source, "camera"))


def _parse_ros(data: dict[str, Any], source: str, default_name: str) -> RGBDRig:
    K = _matrix_data(data.get("camera_matrix", data.get("k", data.get("K"))))  # noqa: N806
    dist = _matrix_data(data.get("distortion_coefficients", data.get("d", data.get("D"))))
    width = data.get("image_width", data.get("width"))
    height = data.get("image_height", data.get("height"))
    name = str(data.get("camera_name", default_name))
    return _single_camera_rig(K, dist, data.get("distortion_model"), width, height, source, name)


def _parse_opencv(text: str, source: str, default_name: str) -> RGBDRig:
    import cv2

    # FileStorage wants a file or an in-memory string; ``%YAML:1.0`` header is optional for it.
    body = text if text.lstrip().startswith("%YAML") else "%YAML:1.0\n---\n" + text
    try:
        fs = cv2.FileStorage(body, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
    except cv2.error as exc:
        raise RigError(f"not a valid OpenCV FileStorage file: {' '.join(str(exc).split())[:200]}", source=source) from exc

    def node(*names: str) -> Any:
        for n in names:
            nd = fs.getNode(n)
            if not nd.empty():
                return nd
        return None

    def matrix(*names: str) -> list[float] | None:
        nd = node(*names)
        if nd is None:
            return None
        if nd.isSeq():
            return [nd.at(i).real() for i in range(nd.size())]
        m = nd.mat()
        return None if m is None else [float(x) for x in m.ravel()]

    def scalar(*names: str) -> Any:
        nd = node(*names)
        return None if nd is None else nd.real()

    K = matrix("camera_matrix", "cameraMatrix", "K", "intrinsics")  # noqa: N806
    dist = matrix("distortion_coefficients", "dist_coeffs", "distCoeffs", "D")
    width, height = scalar("image_width", "width"), scalar("image_height", "height")
    size = matrix("image_size", "imageSize")
    if (width is None or height is None) and size and len(size) == 2:
        width, height = size
    model_node = node("distortion_model")
    model = model_node.string() if model_node is not None else None
    fs.release()
    if re.fullmatch(r"\s*", model or ""):
        model = None
    return _single_camera_rig(K, dist, model, width, height, source, default_name)
