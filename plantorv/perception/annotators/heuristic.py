"""``heuristic``: the embedded, offline annotator — colour, shape and size from pixels and metric points.

* **Colour**: :func:`plantorv.perception.color.mask_color` (CIELAB hue / lightness, median over the mask
  interior).
* **Shape**: ``tray`` when the segmenter found a hollow, low object; otherwise from the top face in the
  table plane: a top face filling < 0.83 of its minimum-area rectangle is a ``cylinder`` (a disc fills
  π/4) — unless another object rests on it, which hides part of its top (the lower block of a stack);
  a cuboid whose longest side and height stay under 8 cm is a ``block``, a larger one a ``box``, and so is
  one whose top nothing hides with an elongated footprint (≥ 1.3 : 1, over 5.8 cm long) or, standing on
  the table or a tray floor, flat (over 5.8 cm long and less than 0.55 of that tall).
* **Size class**: ``small`` when the longest of footprint sides and height is under 6 cm, else
  ``large``.
* **Tag**: without labels, "<Colour> <shape>". With a closed label list every label is scored by the
  words it contains:

  ======================  =========================================================================
  colour words            +3 when it names our colour (+2 when it names several, ours among them),
                          +1 when it names a neighbouring achromatic one (white/grey, grey/black),
                          −3 when it names only other colours
  shape words             +2 same shape family (block: block/brick/lego/cube/tower; tray: tray/bin/
                          basket/container; cylinder: cylinder/bottle/cup/can/mug; box: box/carton/
                          package), +0.5 block↔box, −0.5 block↔cylinder, −2 another family
  size words              +1 matching (small/little/mini/tiny vs large/big/wide/tall/long), −1 opposite
  known nouns             up to +1.5 by how close our longest extent is to the noun's typical size
                          (a charger brick ~10 cm, a plug adapter ~5 cm): tells apart labels that differ
                          only in the noun
  ======================  =========================================================================

  The best label wins; ``confidence`` = colour confidence × clip(0.4 + margin / 4, 0, 1) where margin is
  the gap to the runner-up. A best score below ``MIN_SCORE`` (2.25: colour alone, or shape plus size or
  noun), or confidence below ``min_confidence``, gives
  :data:`UNKNOWN_TAG`.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from plantorv.backend import Backend
from plantorv.perception.base import UNKNOWN_TAG, Annotation, BackendOptions, FrameContext, Segment
from plantorv.perception.color import COLOR_SYNONYMS, COLOR_WORDS, mask_color, rgb_to_lab
from plantorv.perception.geometry import Measure, measure, rect_contains

SHAPE_WORDS: dict[str, frozenset[str]] = {
    "block": frozenset({"block", "brick", "lego", "cube", "tower", "duplo"}),
    "tray": frozenset({"tray", "bin", "basket", "container"}),
    "cylinder": frozenset({"cylinder", "bottle", "cup", "can", "mug", "tube", "jar", "tape", "roll"}),
    "box": frozenset({"box", "carton", "package", "case", "pack"}),
}
SIZE_WORDS = {
    "small": frozenset({"small", "little", "mini", "tiny", "short"}),
    "large": frozenset({"large", "big", "wide", "tall", "long", "huge"}),
}
# Typical longest extent (m) of nouns whose labels may differ only in the noun.
NOUN_SIZES_M: dict[str, float] = {
    "charger": 0.10, "adapter": 0.05, "tape": 0.065, "wallet": 0.11, "calculator": 0.15, "wrench": 0.20,
    "bottle": 0.22, "cup": 0.09, "mug": 0.10, "can": 0.12, "ping": 0.04, "ball": 0.05,
    "phone": 0.15, "remote": 0.17, "meter": 0.15, "voltimeter": 0.16, "voltmeter": 0.16,
}
CYLINDER_FILL = 0.85  # between a disc (π/4 ≈ 0.785; ~0.845 at half resolution) and a box top seen partly occluded (≥ 0.86)
BLOCK_MAX_M = 0.08
# Blocks are near-cubic toys (sides within 1.25 : 1); a cuboid longer than the largest of them with an
# elongated footprint is a box. Measured on 40 random scenes: blocks reach 1.28 : 1 with noise, boxes of
# 6-8 cm start at 1.36 : 1.
BOX_MIN_ASPECT = 1.3
BOX_MIN_LONG_M = 0.058
# A cuboid that long and less tall than this share of its long side is a box too (a flat one). The
# simulator's blocks are at least 0.64 as tall as long, measured down to 0.62 (a footprint reads ~5 mm
# long); on 60 random scenes most flat boxes measure 0.28-0.55. Only where it stands low: the upper block
# of a stack shows less of its height.
BOX_MAX_FLATNESS = 0.55
LOW_STANDING_M = 0.015
SMALL_MAX_M = 0.06
# One kind of evidence (a shape word alone) is not enough to claim a label: the robot's grey cylindrical
# base must not become the only cylinder in the list.
MIN_SCORE = 2.25
# Lightness depends on the light a face gets: the shaded side of a white object is as dark as the lit top
# of a grey one, and the lower block of a stack shows only a side. Neighbouring achromatic names are
# therefore weak evidence rather than a contradiction; a label naming our own colour still wins.
ACHROMATIC_NEIGHBOURS = frozenset({frozenset(("white", "grey")), frozenset(("grey", "black"))})


def _words(text: str) -> list[str]:
    return [COLOR_SYNONYMS.get(w, w) for w in re.findall(r"[a-z0-9]+", text.lower())]


@dataclass(frozen=True, slots=True)
class Properties:
    color: str
    color_confidence: float
    shape: str
    size_class: str
    extent_m: float | None  # longest of footprint sides and height


def _measure(ctx: FrameContext, seg: Segment) -> Measure | None:
    if ctx.support_plane is None:
        return None
    return measure(ctx.points_camera[seg.mask], ctx.support_plane, tray=seg.kind_hint == "tray")


def _covered(i: int, measures: list[Measure | None], segments: list[Segment]) -> bool:
    """Does another object rest on object ``i`` (its footprint centre over ours, its lowest point at our top)?"""
    m = measures[i]
    if m is None:
        return False
    # Our visible footprint misses the hidden back, by up to half of what rests on it: the lower block of
    # a stack seen past a neighbour may show one side face only. What rests on us starts at our top; an
    # object behind us shows its lowest visible point higher, where our top hides the rest of it.
    # A wider object on us hides our top and the upper part of our sides too: we show a band under it,
    # whose top lies below its bottom by up to how far it overhangs; its footprint then covers our centre.
    return any(
        j != i and o is not None and segments[j].kind_hint != "tray"
        and ((m.top_m - 0.01 <= o.low_m <= m.top_m + 0.015
              and rect_contains(m, o.center_ab, margin=0.02 + 0.5 * min(o.size_ab)))
             or (m.top_m - 0.01 <= o.low_m <= m.top_m + OVERHANG_M and min(o.size_ab) > min(m.size_ab)
                 and rect_contains(o, m.center_ab, margin=0.005)))
        for j, o in enumerate(measures)
    )


OVERHANG_M = 0.04  # how much of a narrower lower block's sides a wider one on it may hide from the camera


def _elongated(m: Measure) -> bool:
    long_m, short_m = max(m.size_ab), min(m.size_ab)
    return long_m >= BOX_MIN_LONG_M and long_m >= BOX_MIN_ASPECT * short_m


def _flat(m: Measure, height: float) -> bool:
    long_m = max(m.size_ab)
    return long_m >= BOX_MIN_LONG_M and height < BOX_MAX_FLATNESS * long_m and m.low_m < LOW_STANDING_M


def describe(ctx: FrameContext, seg: Segment, lab: np.ndarray | None = None, meas: Measure | None = None,
             covered: bool = False) -> Properties:
    """Colour, shape and size of one mask; ``covered``: another object rests on it."""
    color, c_conf, _ = mask_color(ctx.rgb, seg.mask, lab)
    if meas is None:
        meas = _measure(ctx, seg)
    extent = None
    shape = "tray" if seg.kind_hint == "tray" else "block"
    if meas is not None:
        height = max(meas.top_m - max(meas.low_m, 0.0), 0.0)  # its own height, not its top above the table
        extent = max(meas.size_ab[0], meas.size_ab[1], height)
        if shape != "tray":
            if meas.top_fill < CYLINDER_FILL and not covered:
                shape = "cylinder"
            elif extent > BLOCK_MAX_M or (not covered and (_elongated(meas) or _flat(meas, height))):
                shape = "box"
    size_class = "large" if extent is None or extent >= SMALL_MAX_M or shape == "tray" else "small"
    return Properties(color, c_conf, shape, size_class, extent)


def score_label(label: str, props: Properties) -> float:
    words = _words(label)
    wset = set(words)
    score = 0.0
    colours = [w for w in words if w in COLOR_WORDS]
    if colours:
        if props.color in colours:
            score += 3.0 if len(set(colours)) == 1 else 2.0
        elif any(frozenset((props.color, c)) in ACHROMATIC_NEIGHBOURS for c in colours):
            score += 1.0
        else:
            score -= 3.0
    families = {f for f, ws in SHAPE_WORDS.items() if wset & ws}
    if families:
        if props.shape in families:
            score += 2.0
        elif {props.shape} | families <= {"block", "box"}:
            # A box is a big or flat block, and where one ends is a threshold on measured sides: less
            # sure than an exact colour is, so a label of our colour and the neighbouring shape beats one
            # of the neighbouring grey and our shape (a grey box measured as a block is not "black block").
            score += 0.5
        elif {props.shape} | families <= {"block", "cylinder"}:
            score -= 0.5  # an occluded block top can look round
        else:
            score -= 2.0
    for cls, ws in SIZE_WORDS.items():
        if wset & ws:
            score += 1.0 if cls == props.size_class else -1.0
    if props.extent_m:
        for w in words:
            if w in NOUN_SIZES_M:
                score += 1.5 * max(0.0, 1.0 - abs(math.log(props.extent_m / NOUN_SIZES_M[w])) / math.log(2.0))
    return score


class HeuristicAnnotator(Backend):
    """Embedded default annotator; offline and deterministic."""

    name = "heuristic"

    def __init__(self, options: BackendOptions | None = None, min_confidence: float = 0.3, **_: object) -> None:
        super().__init__(options)
        self.min_confidence = min_confidence

    def annotate(self, ctx: FrameContext, segments: list[Segment]) -> list[Annotation]:
        lab = rgb_to_lab(ctx.rgb) if segments else None
        measures = [_measure(ctx, s) for s in segments]
        return [self._one(ctx, s, lab, measures[i], _covered(i, measures, segments)) for i, s in enumerate(segments)]

    def _one(self, ctx: FrameContext, seg: Segment, lab: np.ndarray | None, meas: Measure | None,
             covered: bool) -> Annotation:
        p = describe(ctx, seg, lab, meas, covered)
        composed = f"{p.color.capitalize()} {p.shape}"
        desc = f"{p.size_class} {p.color} {p.shape}"
        if p.extent_m is not None:
            desc += f", about {p.extent_m * 100:.0f} cm across"
        labels = [lb for lb in (ctx.labels or ()) if lb.strip() and lb.strip() != UNKNOWN_TAG]
        if not labels:
            return Annotation(tag=composed, description=desc, color=p.color, shape=p.shape,
                              size_class=p.size_class, confidence=p.color_confidence)
        scored = sorted(((score_label(lb, p), lb) for lb in labels), key=lambda t: -t[0])
        best, tag = scored[0]
        runner = scored[1][0] if len(scored) > 1 else min(0.0, best - 4.0)
        conf = p.color_confidence * float(np.clip(0.4 + (best - runner) / 4.0, 0.0, 1.0))
        color = p.color
        if best < MIN_SCORE or conf < self.min_confidence:
            tag = UNKNOWN_TAG
        else:
            # The colour attribute must agree with the tag: a shaded white side measures grey, and the
            # knowledge layer matches objects to trays by colour.
            named = {w for w in _words(tag) if w in COLOR_WORDS}
            if len(named) == 1:
                color = named.pop()
        return Annotation(tag=tag, description=desc, color=color,
                          shape=p.shape, size_class=p.size_class, confidence=conf)
