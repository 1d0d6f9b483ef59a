"""Colour spaces and colour naming robust to shading.

Naming works in CIELAB (D65): lightness L* says white / grey / black for low-chroma pixels, the hue
angle atan2(b*, a*) names chromatic ones. Lambertian shading scales linear RGB, which in Lab mostly moves
L* and shrinks chroma while keeping the hue angle, so hue is what separates colours and chroma only gates
"is this colourful at all". Statistics are medians over the mask interior (edges excluded: they mix the
object with its surroundings).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

# Hue-angle sectors in degrees (CIELAB, D65), measured on sRGB reference colours and on the shaded
# palette of the synthetic world. Each entry: (name, start, end); ranges wrap at 360.
HUE_SECTORS: tuple[tuple[str, float, float], ...] = (
    ("red", 10.0, 55.0),
    ("orange", 55.0, 88.0),
    ("yellow", 88.0, 115.0),
    ("green", 115.0, 200.0),
    ("cyan", 200.0, 235.0),
    ("blue", 235.0, 300.0),
    ("purple", 300.0, 335.0),
    ("pink", 335.0, 10.0),
)
ACHROMATIC_CHROMA = 14.0  # below this C*ab a surface reads as white/grey/black
WHITE_L = 84.0  # judged on the brightest quarter of the pixels (the lit face)
BLACK_L = 32.0
LIT_CHROMA = 18.0  # a lit face this colourful names the hue of a mask whose median reads achromatic
DARK_MIN_CHROMA = 8.0  # below BLACK_L, a chroma this high and DARK_CHROMA_RATIO × L* names a hue
DARK_CHROMA_RATIO = 0.8
BROWN_CHROMA = 36.0
COLOR_WORDS = ("red", "orange", "yellow", "green", "cyan", "blue", "purple", "pink", "brown", "white", "grey",
               "black")
COLOR_SYNONYMS = {"gray": "grey", "violet": "purple", "magenta": "pink", "turquoise": "cyan", "silver": "grey",
                  "metallic": "grey", "golden": "yellow", "gold": "yellow"}


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """uint8 RGB (..., 3) → float32 CIELAB (L 0–100, a and b about ±128)."""
    a = np.asarray(rgb)
    flat = a.reshape(-1, 1, 3).astype(np.float32) / 255.0
    return np.asarray(cv2.cvtColor(flat, cv2.COLOR_RGB2Lab)).reshape(a.shape).astype(np.float32)


_C = np.arange(256, dtype=np.float64) / 255.0
_SRGB_LUT = np.where(_C <= 0.04045, _C / 12.92, ((_C + 0.055) / 1.055) ** 2.4).astype(np.float32)


def srgb_to_linear(rgb: np.ndarray) -> np.ndarray:
    """uint8 sRGB → float32 linear RGB in [0, 1] (table lookup)."""
    return np.asarray(_SRGB_LUT[np.asarray(rgb, dtype=np.uint8)])


def name_lab(lab: np.ndarray) -> tuple[str, float]:
    """One Lab triple → (colour name, confidence 0–1). Confidence drops near sector and chroma boundaries."""
    lightness, a, b = (float(x) for x in lab)
    chroma = math.hypot(a, b)
    # In deep shade every colour loses chroma with its lightness: a brown block in a bottle's shadow
    # (L* 10, C* 13) is still far more colourful for its lightness than a black one (C* ~2).
    deep_hue = lightness < BLACK_L and chroma >= DARK_MIN_CHROMA and chroma >= DARK_CHROMA_RATIO * lightness
    if chroma < ACHROMATIC_CHROMA and not deep_hue:
        if lightness >= WHITE_L:
            name, margin = "white", (lightness - WHITE_L) / 15.0
        elif lightness <= BLACK_L:
            name, margin = "black", (BLACK_L - lightness) / 15.0
        else:
            name, margin = "grey", min(lightness - BLACK_L, WHITE_L - lightness) / 15.0
        margin = min(margin, (ACHROMATIC_CHROMA - chroma) / ACHROMATIC_CHROMA + 0.3)
        return name, float(np.clip(0.5 + margin, 0.3, 1.0))
    hue = math.degrees(math.atan2(b, a)) % 360.0
    for name, start, end in HUE_SECTORS:
        inside = start <= hue < end if start < end else (hue >= start or hue < end)
        if inside:
            span = (end - start) % 360.0
            off = (hue - start) % 360.0
            edge = min(off, span - off)
            if name in ("orange", "red", "yellow") and 40.0 <= hue < 95.0 and chroma < BROWN_CHROMA:
                name = "brown"  # a dull orange-yellow hue reads as brown
            chroma_margin = (chroma - ACHROMATIC_CHROMA) / ACHROMATIC_CHROMA
            return name, float(np.clip(0.5 + min(edge / 15.0, chroma_margin), 0.3, 1.0))
    return "grey", 0.3  # pragma: no cover - the sectors cover the circle


def interior(mask: np.ndarray, min_pixels: int = 20) -> np.ndarray:
    """The mask eroded so that boundary pixels (mixed with the background) are left out, if enough remain."""
    m = mask.astype(np.uint8)
    for radius in (3, 2, 1):
        er = cv2.erode(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1)))
        if int(er.sum()) >= min_pixels:
            return er.astype(bool)
    return mask.astype(bool)


def mask_color(rgb: np.ndarray, mask: np.ndarray, lab: np.ndarray | None = None) -> tuple[str, float, np.ndarray]:
    """Name the dominant colour under ``mask``: (name, confidence, median Lab).

    For low-chroma surfaces the lightness comes from the brightest half of the pixels: a white block's
    shaded side faces are grey, its lit top is white.
    """
    inner = interior(mask)
    values = (lab if lab is not None else rgb_to_lab(rgb))[inner]
    if values.shape[0] == 0:
        return "grey", 0.0, np.zeros(3, dtype=np.float32)
    med = np.median(values, axis=0)
    if math.hypot(float(med[1]), float(med[2])) < ACHROMATIC_CHROMA:
        # Shading shrinks chroma: a brown or purple block whose shaded faces fill most of the mask reads
        # grey or black by its median. Its lit quarter shows the hue, when it has one.
        lit = values[values[:, 0] >= np.percentile(values[:, 0], 75)]
        lit_med = np.median(lit, axis=0) if lit.shape[0] else med
        if math.hypot(float(lit_med[1]), float(lit_med[2])) >= LIT_CHROMA:
            med = lit_med
        else:
            med = med.copy()
            med[0] = float(np.percentile(values[:, 0], 75))
    name, conf = name_lab(med)
    return name, conf, med.astype(np.float32)
