"""Chromaticity features of the ``geometric`` segmenter: shading-invariant colour and its distance."""

from __future__ import annotations

import cv2
import numpy as np

from plantorv.perception.color import srgb_to_linear


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """(H, W, 3): r/(r+g+b), g/(r+g+b) of linear RGB (shading-invariant) and the linear intensity sum."""
    lin = cv2.GaussianBlur(srgb_to_linear(rgb), (3, 3), 0)
    s = lin.sum(axis=2) + np.float32(1e-3)
    return np.dstack([lin[..., 0] / s, lin[..., 1] / s, s]).astype(np.float32)


def chroma_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between chromaticity features (..., 3); dark or grey pixels have unreliable chromaticity,
    so the intensity ratio counts too (white vs black), but only beyond the range shading produces."""
    dc = np.hypot(a[..., 0] - b[..., 0], a[..., 1] - b[..., 1])
    di = np.abs(np.log(a[..., 2]) - np.log(b[..., 2]))
    return np.asarray(dc + 0.05 * np.maximum(di - 1.2, 0.0))


def piece_distance(a: np.ndarray, b: np.ndarray, lit: float = 0.15) -> float:
    """Colour distance between two pieces' median features, for deciding whether they are two objects:
    the chromaticity of dark pieces is mostly sensor noise, so it counts only in proportion to the
    darker piece's light (below ``lit``), and a brightness ratio beyond what shading makes (×4) counts
    instead (a black block on a brown one)."""
    weight = float(np.clip(min(a[2], b[2]) / lit, 0.0, 1.0))
    dc = float(np.hypot(a[0] - b[0], a[1] - b[1]))
    di = abs(float(np.log(a[2]) - np.log(b[2])))
    return weight * dc + 0.2 * max(di - float(np.log(4.0)), 0.0)


def color_bins(feat: np.ndarray, bins: tuple[int, int, int]) -> np.ndarray:
    """The flat histogram bin of every (r, g, s) feature: ``bins`` cells of r and g chromaticity and of
    log intensity (from a very dark 0.004 to a white 3.0 of linear RGB summed)."""
    lo, hi = float(np.log(0.004)), float(np.log(3.0))
    r = np.clip((feat[..., 0] * bins[0]).astype(np.int32), 0, bins[0] - 1)
    g = np.clip((feat[..., 1] * bins[1]).astype(np.int32), 0, bins[1] - 1)
    ls = (np.log(np.maximum(feat[..., 2], 1e-4)) - lo) / (hi - lo)
    s = np.clip((ls * bins[2]).astype(np.int32), 0, bins[2] - 1)
    return np.asarray((r * bins[1] + g) * bins[2] + s)
