"""Read and write colour and depth images with errors that name the file."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from plantorv.errors import InputError
from plantorv.io.atomic import write_atomic

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _truncated(data: np.ndarray) -> bool:
    """A PNG without its IEND chunk or a JPEG without its EOI marker (trailing bytes allowed)."""
    head, tail = data[:8].tobytes(), data[-4096:].tobytes()
    if head == _PNG_SIGNATURE:
        return b"IEND" not in tail
    if head[:2] == b"\xff\xd8":
        return b"\xff\xd9" not in tail
    return False


def _read(path: str | Path, flags: int, what: str) -> np.ndarray:
    p = Path(path)
    if not p.exists():
        raise InputError(f"{what} file not found", source=path)
    if not p.is_file():
        raise InputError(f"{what} path is not a file", source=path)
    data = np.fromfile(p, dtype=np.uint8)
    if _truncated(data):
        # Checked before decoding: libpng/libjpeg would print their own complaint on the process's stderr.
        raise InputError(f"not a readable image (truncated: no end marker); give a valid {what} image", source=path)
    img = cv2.imdecode(data, flags) if data.size else None
    if img is None:
        raise InputError(f"not a readable image (truncated or not PNG/JPEG); give a valid {what} image", source=path)
    return np.asarray(img)


def read_rgb(path: str | Path) -> np.ndarray:
    """A colour image as (H, W, 3) uint8 in RGB order."""
    img = _read(path, cv2.IMREAD_UNCHANGED, "colour")
    if img.dtype != np.uint8:
        raise InputError(f"colour image must be 8-bit, got {img.dtype}", source=path)
    if img.ndim == 2:
        img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
    elif img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2RGB)
    else:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(img)


def read_depth(path: str | Path) -> np.ndarray:
    """A depth image as stored: single-channel uint16 in the rig's depth units (0 = invalid).

    8-bit and multi-channel images are refused: they are almost always a visualisation, not depth.
    """
    p = Path(path)
    if p.suffix.lower() == ".npy":
        try:
            arr = np.load(p, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(f"not a readable .npy depth array: {exc}", source=path) from exc
        if arr.ndim != 2 or arr.dtype not in (np.uint16, np.float32, np.float64):
            raise InputError(
                f"depth array must be 2-D uint16 or float, got shape {arr.shape} dtype {arr.dtype}", source=path
            )
        return arr
    img = _read(path, cv2.IMREAD_UNCHANGED, "depth")
    if img.ndim != 2:
        raise InputError(f"depth image must be single-channel, got {img.shape[2]} channels", source=path)
    if img.dtype != np.uint16:
        raise InputError(
            f"depth image must be 16-bit (uint16 depth units, e.g. mm), got {img.dtype}; "
            "an 8-bit image is a visualisation, not depth",
            source=path,
        )
    return img


def read_labels_image(path: str | Path) -> np.ndarray:
    """An instance-label image: single-channel 8- or 16-bit ids (0 = background), as int32."""
    img = _read(path, cv2.IMREAD_UNCHANGED, "instance-label")
    if img.ndim != 2 or img.dtype not in (np.uint8, np.uint16):
        raise InputError(f"instance labels must be a single-channel 8/16-bit image, got shape {img.shape} "
                         f"dtype {img.dtype}", source=path)
    return img.astype(np.int32)


def write_rgb(path: str | Path, rgb: np.ndarray) -> Path:
    bgr = cv2.cvtColor(np.asarray(rgb), cv2.COLOR_RGB2BGR)
    return _write(path, bgr)


def write_depth(path: str | Path, depth: np.ndarray) -> Path:
    d = np.asarray(depth)
    if d.dtype != np.uint16:
        raise ValueError(f"depth PNGs are uint16, got {d.dtype}")
    return _write(path, d)


def _write(path: str | Path, image: np.ndarray) -> Path:
    ext = Path(path).suffix or ".png"
    ok, buf = cv2.imencode(ext, image)
    if not ok:
        raise InputError(f"cannot encode image as {ext}", source=path)
    return write_atomic(path, lambda p: p.write_bytes(buf.tobytes()))
