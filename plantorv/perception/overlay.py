"""The overlay PNG: objects outlined on the colour image, with labels that do not cover each other.

Each object gets a light fill (the object's own colour stays visible through it) and an outline in its
palette colour; its grasp point is a cross. Its label (id, tag, depth) sits on a dark box at the first
free place among above, below, inside and beside the object's box — free meaning inside the image and
overlapping no label placed before; when none is free the label goes to the nearest free spot found by
stepping away from the object, with a thin leader line back to it.
"""

from __future__ import annotations

import cv2
import numpy as np

from plantorv.model.scene import Scene, SceneObject

Rect = tuple[int, int, int, int]  # x, y, w, h


def _palette(i: int) -> tuple[int, int, int]:
    hue = (i * 47) % 180
    rgb = cv2.cvtColor(np.array([[[hue, 220, 255]]], dtype=np.uint8), cv2.COLOR_HSV2RGB)[0, 0]
    return (int(rgb[0]), int(rgb[1]), int(rgb[2]))


def _overlaps(a: Rect, b: Rect, pad: int) -> bool:
    return not (a[0] + a[2] + pad <= b[0] or b[0] + b[2] + pad <= a[0] or a[1] + a[3] + pad <= b[1]
                or b[1] + b[3] + pad <= a[1])


def _fits(r: Rect, w: int, h: int) -> bool:
    return r[0] >= 0 and r[1] >= 0 and r[0] + r[2] <= w and r[1] + r[3] <= h


def place_label(box: Rect, size: tuple[int, int], taken: list[Rect], image: tuple[int, int], pad: int = 2
                ) -> tuple[Rect, bool]:
    """Where a label of ``size`` (w, h) goes for an object with bounding ``box``: (rect, next to the
    object). ``taken``: labels placed before; ``image``: (width, height)."""
    bx, by, bw, bh = box
    lw, lh = size
    iw, ih = image
    near = [(bx, by - lh - pad), (bx, by + bh + pad), (bx + pad, by + pad), (bx + bw + pad, by),
            (bx - lw - pad, by), (bx + bw - lw, by - lh - pad), (bx + bw - lw, by + bh + pad)]
    for x, y in near:
        r = (int(x), int(y), lw, lh)
        if _fits(r, iw, ih) and not any(_overlaps(r, t, pad) for t in taken):
            return r, True
    cx, cy = bx + bw // 2, by + bh // 2
    for step in range(1, 40):
        for dx, dy in ((0, -1), (0, 1), (1, 0), (-1, 0), (1, -1), (-1, -1), (1, 1), (-1, 1)):
            x = int(np.clip(cx - lw // 2 + dx * step * lw // 2, 0, max(0, iw - lw)))
            y = int(np.clip(cy - lh // 2 + dy * step * (lh + pad), 0, max(0, ih - lh)))
            r = (x, y, lw, lh)
            if not any(_overlaps(r, t, pad) for t in taken):
                return r, False
    x, y = int(np.clip(bx, 0, max(0, iw - lw))), int(np.clip(by - lh, 0, max(0, ih - lh)))
    return (x, y, lw, lh), True


def _text(o: SceneObject) -> str:
    depth = o.grasp_depth_mm if o.grasp_depth_mm is not None else o.depth_mm
    return f"{o.id.removeprefix('obj_')} {o.tag}" + (f" {depth:.0f}mm" if depth is not None else "")


def draw_overlay(rgb: np.ndarray, scene: Scene, alpha: float = 0.22) -> np.ndarray:
    """An RGB image (same size as ``rgb``) with every object of ``scene`` drawn on it."""
    out, _ = draw_overlay_with_labels(rgb, scene, alpha)
    return out


def draw_overlay_with_labels(rgb: np.ndarray, scene: Scene, alpha: float = 0.22) -> tuple[np.ndarray, list[Rect]]:
    """:func:`draw_overlay`, and the label rectangles it placed (one per object, in object order)."""
    out = np.ascontiguousarray(rgb.copy())
    h, w = out.shape[:2]
    scale = max(0.35, w / 1920 * 0.7)
    thick = max(1, round(w / 900))
    font = cv2.FONT_HERSHEY_SIMPLEX
    colours = [_palette(i) for i in range(len(scene.objects))]
    for o, col in zip(scene.objects, colours, strict=True):
        if o.mask is None:
            continue
        m = o.mask.decode()
        if m.shape != (h, w):
            continue
        out[m] = (out[m] * (1 - alpha) + np.array(col) * alpha).astype(np.uint8)
        contours, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(out, contours, -1, (0, 0, 0), thick + 2, cv2.LINE_AA)
        cv2.drawContours(out, contours, -1, col, thick, cv2.LINE_AA)
    for o in scene.objects:
        if o.grasp_px is not None:
            gu, gv = (round(v) for v in o.grasp_px)
            cv2.drawMarker(out, (gu, gv), (0, 0, 0), cv2.MARKER_CROSS, 8 * thick, thick + 2)
            cv2.drawMarker(out, (gu, gv), (255, 255, 255), cv2.MARKER_CROSS, 8 * thick, thick)
    taken: list[Rect] = []
    # Small objects first: their labels have the fewest good places.
    order = sorted(range(len(scene.objects)), key=lambda i: scene.objects[i].bbox[2] * scene.objects[i].bbox[3])
    placed: dict[int, Rect] = {}
    for i in order:
        o = scene.objects[i]
        text = _text(o)
        (tw, th), base = cv2.getTextSize(text, font, scale, thick)
        rect, beside = place_label(tuple(int(v) for v in o.bbox), (tw + 6, th + base + 6), taken, (w, h))  # type: ignore[arg-type]
        taken.append(rect)
        placed[i] = rect
        x, y, rw, rh = rect
        if not beside:
            bx, by, bw, bh = o.bbox
            cv2.line(out, (x + rw // 2, y + rh // 2), (bx + bw // 2, by + bh // 2), colours[i], thick, cv2.LINE_AA)
        box = out[y:y + rh, x:x + rw]
        out[y:y + rh, x:x + rw] = (box * 0.35).astype(np.uint8)
        cv2.rectangle(out, (x, y), (x + rw - 1, y + rh - 1), colours[i], thick)
        cv2.putText(out, text, (x + 3, y + rh - base - 3), font, scale, (255, 255, 255), thick, cv2.LINE_AA)
    return out, [placed[i] for i in range(len(scene.objects))]
