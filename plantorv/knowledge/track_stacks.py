"""The stacks the robot built, in the photo after acting: one mask for two blocks, or their colours swapped.

The robot knows which block it put on which (the plan's final ``on(X, P)`` with ``X`` moved) and where
``P`` is: where it stood, or where execution put it down (a tower's base moved first). Two readings of
such a stack contradict that record and are corrected here, where the photo's own geometry confirms the
stack (heights within :data:`Z_TOL_M` of the record's):

- **one mask for both**: at ``P``'s place stands one object of ``X``'s or ``P``'s class whose box reaches
  from ``P``'s bottom to ``P``'s top plus ``X``'s height, and nothing is seen on its own on ``P``'s top.
  ``P``'s shaded sides were read as the lower part of ``X`` (a small block under a wider one shows
  nothing else), or ``X`` as the top of ``P``. ``P`` is kept as it was seen before (its mask, box and
  tag; moved, its box where the robot put it and no mask of its own), and the object is ``X``, its box
  cut to its own height on top of ``P``.
- **colours misread**: at ``P``'s place stand two objects, the lower with ``P``'s box and one of ``X``'s
  height on it, but not of ``P``'s and ``X``'s classes (swapped, or both read as one colour). Under
  shading a white block's sides read black and a black block's lit top grey or white. Both take the
  class the record gives them.

The notes say what was corrected; nothing changes when the photo agrees with the record.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping

import numpy as np

from plantorv.knowledge.track import (
    CONTACT_TOL_M,
    NEAR_M,
    base_box,
    class_of,
    next_object_id,
    retagged,
    same_type,
)
from plantorv.logs import get_logger
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import Atom, ObjectSymbol, SymbolicState

log = get_logger("knowledge")

Z_TOL_M = CONTACT_TOL_M  # heights the record and the photo must agree on


def _at(o: ObjectSymbol, xy: tuple[float, float]) -> bool:
    b = base_box(o)
    return b is not None and math.hypot(b[0] - xy[0], b[1] - xy[1]) <= NEAR_M


def resolve_stacks(before_scene: Scene, before: SymbolicState, after: Scene, after_state: SymbolicState,
                   final_atoms: Iterable[Atom], moved: set[str],
                   placed: Mapping[str, tuple[float, float, float, float, float]] | None = None) -> tuple[Scene, list[str]]:
    """``after`` with the stacks the robot built read as it built them (see the module's text).
    ``placed``: symbol → (x, y, bottom, top, yaw) where execution left each object; a block the robot moved
    before building on it (a tower's base put down) is expected there."""
    placed = placed or {}
    objs_b = {o.symbol: o for o in before.objects}
    seen = list(after_state.objects)
    objects = list(after.objects)
    notes: list[str] = []
    used: set[str] = set()
    missing = Counter(class_of(o) for o in before.objects) - Counter(class_of(o) for o in seen)
    for a in sorted(final_atoms, key=str):
        if a.predicate != "on" or a.args[0] not in moved or not {*a.args} <= set(objs_b):
            continue  # only the stacks the robot built
        x, p = objs_b[a.args[0]], objs_b[a.args[1]]
        where = placed.get(p.symbol) if p.symbol in moved else None  # P moved first: where execution left it
        pb = where[:4] if where is not None else (None if p.symbol in moved else base_box(p))
        xb = base_box(x)
        if pb is None or xb is None:
            continue
        here = [o for o in seen if o.scene_id not in used and _at(o, pb[:2])]
        h_x = xb[3] - xb[2]
        swap = _swapped(here, x, p, pb, h_x)
        if swap is not None:
            lower, upper = swap
            objects = retagged(objects, {lower.scene_id: p, upper.scene_id: x})
            used |= {lower.scene_id, upper.scene_id}
            notes.append(f"{lower.scene_id} ({lower.tag!r}) under {upper.scene_id} ({upper.tag!r}) where {x.symbol} was "
                         f"put on {p.symbol}: taken as {p.symbol} under {x.symbol}")
            continue
        found = _merged(here, x, p, pb, h_x)
        if found is not None:
            merged, mb = found
            top = min(pb[3] + h_x, mb[3])
            objects = retagged(_split(objects, before_scene, merged, p, top, top - pb[3], where, after), {merged.scene_id: x})
            used.add(merged.scene_id)
            notes.append(f"{merged.scene_id} ({merged.tag or merged.type}) reaches from {p.symbol}'s bottom to its "
                         f"top plus {x.symbol}'s height: taken as {x.symbol} on {p.symbol}, "
                         + ("where the robot put it" if where else "which has not moved"))
            continue
        if missing[class_of(p)] > 0 and class_of(x) not in missing:
            up = _held_up(here, x, pb)
            if up is not None:  # X rests at P's top height where P is: P is under it, out of sight
                objects = _restore(objects, before_scene, p, where, after)
                used.add(up.scene_id)
                missing[class_of(p)] -= 1
                notes.append(f"{up.scene_id} ({up.tag or up.type}) rests at {p.symbol}'s top height where {x.symbol} was put "
                             f"on it: {p.symbol} is taken as under it, out of sight")
    for n in notes:
        log.info("stack re-read: %s", n)
    return (after.model_copy(update={"objects": tuple(objects)}), notes) if notes else (after, [])


def _merged(here: list[ObjectSymbol], x: ObjectSymbol, p: ObjectSymbol, pb: tuple[float, float, float, float],
            h_x: float) -> tuple[ObjectSymbol, tuple[float, float, float, float]] | None:
    """One object of ``x``'s or ``p``'s class (and its box) reaching from ``p``'s bottom to its top plus
    ``x``'s height, with nothing seen on its own where ``x`` should start."""
    boxes = [(o, b) for o in here if (b := base_box(o)) is not None]
    if any(abs(b[2] - pb[3]) <= Z_TOL_M for _, b in boxes):
        return None  # something stands on P's top face: the stack is seen apart
    for o, b in boxes:
        # Its top at P's top plus X's height — or lower, down to a block standing clear of P's top: X's
        # height as first measured may include what stood hidden under it then.
        if class_of(o) in (class_of(x), class_of(p)) and abs(b[2] - pb[2]) <= Z_TOL_M \
                and pb[3] + Z_TOL_M < b[3] <= pb[3] + h_x + Z_TOL_M:
            return o, b
    return None


def _held_up(here: list[ObjectSymbol], x: ObjectSymbol, pb: tuple[float, float, float, float]) -> ObjectSymbol | None:
    """An object of ``x``'s class whose bottom is at the top of ``p``'s box (``pb``): something holds it up there."""
    for o in here:
        b = base_box(o)
        if b is not None and class_of(o) == class_of(x) and abs(b[2] - pb[3]) <= Z_TOL_M:
            return o
    return None


def _swapped(here: list[ObjectSymbol], x: ObjectSymbol, p: ObjectSymbol, pb: tuple[float, float, float, float],
             h_x: float) -> tuple[ObjectSymbol, ObjectSymbol] | None:
    """A lower object with ``p``'s box and one of ``x``'s height on it, not both of the record's classes."""
    for lo in here:
        lb = base_box(lo)
        if lb is None or not same_type(lo.type, p.type) or abs(lb[2] - pb[2]) > Z_TOL_M or abs(lb[3] - pb[3]) > Z_TOL_M:
            continue
        for up in here:
            ub = base_box(up)
            if up is lo or ub is None or not same_type(up.type, x.type):
                continue
            if abs(ub[2] - lb[3]) <= Z_TOL_M and abs((ub[3] - ub[2]) - h_x) <= Z_TOL_M \
                    and (class_of(lo), class_of(up)) != (class_of(p), class_of(x)):
                return lo, up
    return None


def _split(objects: list[SceneObject], before_scene: Scene, merged: ObjectSymbol, p: ObjectSymbol, top_m: float,
           h_x: float, where: tuple[float, float, float, float, float] | None, after: Scene) -> list[SceneObject]:
    """The merged object cut to its own height on ``top_m``, and ``p`` as it was seen before: where it
    stood, or where the robot put it (``where``; no mask of its own then, its outline is under the other)."""
    out: list[SceneObject] = []
    for o in objects:
        if o.id == merged.scene_id and o.position_base_m is not None and o.size_m is not None:
            cx, cy, _ = o.position_base_m
            o = o.model_copy(update={"position_base_m": (cx, cy, top_m - h_x / 2.0),
                                     "size_m": (o.size_m[0], o.size_m[1], h_x)})
        out.append(o)
    return _restore(out, before_scene, p, where, after)


def _restore(out: list[SceneObject], before_scene: Scene, p: ObjectSymbol, where: tuple[float, float, float, float, float] | None,
             after: Scene) -> list[SceneObject]:
    """``out`` with ``p`` as it was seen before: where it stood, or where the robot put it (``where``; no
    mask of its own then, its outline is under the other)."""
    old = next((o for o in before_scene.objects if o.id == p.scene_id), None)
    if old is None:
        return out
    if where is not None:
        x, y, bottom, top, yaw = where
        centre = (x, y, (bottom + top) / 2.0)
        T = after.rig.T_base_camera if after.rig is not None else None  # noqa: N806
        cam = None if T is None else tuple(float(v) for v in T.inverse().apply(np.asarray(centre)))
        old = old.model_copy(update={"position_base_m": centre, "position_camera_m": cam, "footprint_yaw_rad": yaw,
                                     "mask": None, "grasp_px": None, "grasp_depth_mm": None})
    out.append(old.model_copy(update={"id": next_object_id(out)}))
    return out
