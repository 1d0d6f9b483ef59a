"""Images as a VLM receives them: encoded bytes, the scene downscaled, object crops.

Encoding is deterministic (same pixels → same bytes), which the content-hash cache relies on.
"""

from __future__ import annotations

import cv2
import numpy as np

from plantorv.errors import PerceptionError
from plantorv.net.providers import EncodedImage

SCENE_SHORT_SIDE = 768  # the VLM back-ends rescale to about this anyway (reference §8.2)
CROP_PAD_FRAC = 0.15
CROP_MIN_SIDE = 224  # smaller crops are upscaled 2x (Lanczos), as the reference enhances crops


def encode(rgb: np.ndarray, fmt: str = "png") -> EncodedImage:
    """RGB uint8 → PNG (lossless, default) or JPEG (quality 90) bytes."""
    bgr = np.ascontiguousarray(rgb[..., ::-1])
    if fmt == "png":
        ok, buf = cv2.imencode(".png", bgr)
        media = "image/png"
    elif fmt in ("jpeg", "jpg"):
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])
        media = "image/jpeg"
    else:
        raise PerceptionError(f"unknown image format {fmt!r} for the VLM; use png or jpeg")
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise PerceptionError("image could not be encoded for the VLM")
    return EncodedImage(buf.tobytes(), media)


def downscale_short_side(rgb: np.ndarray, short_side: int = SCENE_SHORT_SIDE) -> tuple[np.ndarray, float]:
    """(image, scale) with the shortest side at most ``short_side``; scale = new / old (≤ 1)."""
    h, w = rgb.shape[:2]
    s = min(1.0, short_side / float(min(h, w)))
    if s >= 1.0:
        return rgb, 1.0
    size = (max(1, round(w * s)), max(1, round(h * s)))
    return cv2.resize(rgb, size, interpolation=cv2.INTER_AREA), s


def object_crop(rgb: np.ndarray, mask: np.ndarray, *, masked: bool = False) -> np.ndarray:
    """The mask's bounding box padded by 15 % per side (clamped); ``masked`` greys out other pixels."""
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        raise PerceptionError("cannot crop an empty mask for the VLM")
    h, w = mask.shape
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
    px, py = round((x1 - x0) * CROP_PAD_FRAC) + 2, round((y1 - y0) * CROP_PAD_FRAC) + 2
    x0, y0, x1, y1 = max(0, x0 - px), max(0, y0 - py), min(w, x1 + px), min(h, y1 + py)
    crop = rgb[y0:y1, x0:x1].copy()
    if masked:
        crop[~mask[y0:y1, x0:x1]] = 128
    if max(crop.shape[:2]) < CROP_MIN_SIDE:
        crop = cv2.resize(crop, (crop.shape[1] * 2, crop.shape[0] * 2), interpolation=cv2.INTER_LANCZOS4)
    return crop
