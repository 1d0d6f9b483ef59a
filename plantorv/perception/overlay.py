"""The overlay PNG: masks, tags, centroids, grasp points and depths drawn on the colour image."""

from __future__ import annotations

import cv2
import numpy as np

from plantorv.model.scene import Scene


def _palette(i: int) -> tuple[int, int, int]:
    hue = (i * 47) % 180
    bgr = cv2.cvtColor(np.array([[[hue, 200, 255]]], dtype=np.uint8), cv2.COLOR_HSV2RGB)[0, 0]
    return (int(bgr[0]), int(bgr[1]), int(bgr[2]))


def draw_overlay(rgb: np.ndarray, scene: Scene, alpha: float = 0.45) -> np.ndarray:
    """An RGB image (same size as ``rgb``) with every object of ``scene`` drawn on it."""
    out = np.ascontiguousarray(rgb.copy())
    h, w = out.shape[:2]
    scale = max(0.35, w / 1920 * 0.9)
    thick = max(1, round(w / 960))
    for i, o in enumerate(scene.objects):
        col = _palette(i)
        if o.mask is not None:
            m = o.mask.decode()
            if m.shape == (h, w):
                out[m] = (out[m] * (1 - alpha) + np.array(col) * alpha).astype(np.uint8)
                contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
                cv2.drawContours(out, contours, -1, col, thick)
        cu, cv = (round(v) for v in o.centroid_px)
        cv2.circle(out, (cu, cv), 2 * thick + 1, (255, 255, 255), -1)
        if o.grasp_px is not None:
            gu, gv = (round(v) for v in o.grasp_px)
            cv2.drawMarker(out, (gu, gv), (0, 0, 0), cv2.MARKER_CROSS, 8 * thick, thick + 1)
            cv2.drawMarker(out, (gu, gv), (255, 255, 255), cv2.MARKER_CROSS, 8 * thick, thick)
        depth = o.grasp_depth_mm if o.grasp_depth_mm is not None else o.depth_mm
        text = f"{o.id} {o.tag}" + (f" {depth:.0f}mm" if depth is not None else "")
        x, y, _, _ = o.bbox
        org = (max(0, x), max(12, y - 4))
        cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), thick + 2, cv2.LINE_AA)
        cv2.putText(out, text, org, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), thick, cv2.LINE_AA)
    return out
