"""Words the knowledge layer knows: colours, object types and their synonyms.

Shared by fact generation (type and colour of an object from its tag) and the instruction grammar
(which words name a colour or a type), so both read a tag the same way.
"""

from __future__ import annotations

import re

from plantorv.model.symbolic import ObjectType

COLORS = (
    "red", "orange", "yellow", "green", "blue", "purple", "pink", "brown", "black", "white", "gray",
    "cyan", "magenta", "silver", "gold", "beige", "transparent",
)
COLOR_SYNONYMS = {"grey": "gray", "violet": "purple", "colour": "color"}

# noun → type; the first type noun in a tag decides the object's type.
TYPE_NOUNS: dict[str, ObjectType] = {
    "block": "block", "cube": "block", "brick": "block", "lego": "block",
    "tray": "tray", "bin": "tray", "basket": "tray", "crate": "tray", "container": "tray",
    "cylinder": "cylinder", "bottle": "cylinder", "cup": "cylinder", "can": "cylinder", "mug": "cylinder",
    "jar": "cylinder", "glass": "cylinder", "tube": "cylinder",
    "box": "box", "package": "box", "carton": "box", "case": "box",
    "robot": "robot", "gripper": "robot", "arm": "robot",
}
SHAPES: dict[str, ObjectType] = {**TYPE_NOUNS, "cuboid": "block", "unknown": "unknown"}


def words(text: str) -> list[str]:
    """Lower-case word tokens with colour synonyms folded and plural nouns singularised."""
    out = []
    for w in re.findall(r"[a-z0-9]+", text.lower()):
        w = COLOR_SYNONYMS.get(w, w)
        out.append(singular(w))
    return out


def singular(w: str) -> str:
    """Crude English singular, enough for object nouns (blocks, boxes, batteries, glasses)."""
    if len(w) <= 3 or w.endswith("ss") or w.endswith("us"):
        return w
    if w.endswith("ies"):
        return w[:-3] + "y"
    if w.endswith(("xes", "ches", "shes", "sses")):
        return w[:-2]
    if w.endswith("s"):
        return w[:-1]
    return w


def color_of(*texts: str | None) -> str | None:
    for t in texts:
        if t:
            for w in words(t):
                if w in COLORS:
                    return w
    return None


def type_of(tag: str, shape: str | None, description: str = "") -> ObjectType:
    """Type from the tag's nouns first (a "red block" whose shape is "box" is a block), then the shape."""
    for w in reversed(words(tag)):  # the head noun is usually last: "black power adapter box"
        if w in TYPE_NOUNS:
            return TYPE_NOUNS[w]
    if shape:
        s = singular(shape.strip().lower())
        if s in SHAPES:
            return SHAPES[s]
    for w in reversed(words(description)):
        if w in TYPE_NOUNS:
            return TYPE_NOUNS[w]
    return "unknown"
