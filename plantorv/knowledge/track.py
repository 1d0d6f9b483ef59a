"""The same objects in the photo after acting: re-identification by where the robot left them.

The photo taken after acting is perceived anew, and its tags come from colour alone. A block seen only
by its shaded sides under the block just stacked on it reads darker than it is ("black block" for the
white one below the red one), and the verification would then say the white block was lost and a
black one appeared. The robot knows better: it knows which objects it moved and where each one ended
(the plan's final symbolic state), and where the others stood. This module uses that prior the way a
tracker does, and only where the photo's own reading is self-contradictory:

- a class (tag, type, colour) the task knew has *fewer* members after, another has *more*;
- an object of the growing class, of the same type (or of none), stands where a missing one is expected (where it
  stood if it did not move; on the object it was put on; inside the tray it was put in);
- then that object is taken as the missing one, and the note says so.

Nothing is invented: counts of objects never change, only which known object a mask is.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable

from plantorv.logs import get_logger
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import Atom, ObjectSymbol, SymbolicState

log = get_logger("knowledge")

# How far (table plane) an object may stand from where it was left and still be it: perception and
# placement error of a block, well under the gap between two blocks side by side.
NEAR_M = 0.03
# Heights the record and the photo must agree on: the contact tolerance of relations.lp (15 mm).
CONTACT_TOL_M = 0.015

ClassKey = tuple[str, str, str]


def class_of(o: ObjectSymbol) -> ClassKey:
    return ((o.tag or "").strip().lower(), o.type, o.color or "")


def next_object_id(objects: Iterable[SceneObject]) -> str:
    """A scene id (``obj_<n>``) none of ``objects`` has, for an object the record says the photo holds."""
    ids = {o.id for o in objects}
    n = len(ids) + 1
    while f"obj_{n}" in ids:
        n += 1
    return f"obj_{n}"


def base_xy(o: ObjectSymbol) -> tuple[float, float] | None:
    """Where ``o`` stands in the table plane of the base frame (None: no base-frame position)."""
    if o.position_m is None or o.frame != "base":
        return None
    return float(o.position_m[0]), float(o.position_m[1])


# Rectangular solids told apart only by a threshold on measured sides: the shaded band of a block in a
# stack can measure as a box, so the record's word decides between them.
_SOLIDS = frozenset({"block", "box"})


def same_type(seen: str, known: str) -> bool:
    """Could an object perceived of type ``seen`` be one the record knows of type ``known``?"""
    return seen in (known, "unknown") or {seen, known} <= _SOLIDS


def _same_kind(seen: ObjectSymbol, known: ObjectSymbol) -> bool:
    """Of the known object's type (a block or a box either way), or of no type the annotator would stand
    by ("Unknown object")."""
    return same_type(seen.type, known.type) or (seen.tag or "").strip().lower().startswith("unknown")


def base_box(o: ObjectSymbol) -> tuple[float, float, float, float] | None:
    """(x, y, bottom, top) of ``o``'s box in the base frame (None: no box there)."""
    if o.position_m is None or o.size_m is None or o.frame != "base":
        return None
    x, y, z = o.position_m
    return float(x), float(y), float(z - o.size_m[2] / 2.0), float(z + o.size_m[2] / 2.0)


def _same_floor(seen: ObjectSymbol, known: ObjectSymbol) -> bool:
    """Does ``seen`` stand on what ``known`` stood on (bottoms within :data:`CONTACT_TOL_M`)? True when
    either has no box to tell."""
    a, b = base_box(seen), base_box(known)
    return a is None or b is None or abs(a[2] - b[2]) <= CONTACT_TOL_M


def expected_places(before: SymbolicState, final_atoms: Iterable[Atom], moved: set[str]
                    ) -> dict[str, tuple[tuple[float, float], float]]:
    """Each object of ``before`` → (where it should stand now, how far from there it may be)."""
    objects = {o.symbol: o for o in before.objects}
    final = list(final_atoms)
    out: dict[str, tuple[tuple[float, float], float]] = {}
    for s, o in objects.items():
        xy = base_xy(o)
        if s not in moved:
            if xy is not None:
                out[s] = (xy, NEAR_M)
            continue
        for a in final:
            if a.args[:1] != (s,) or a.predicate not in ("on", "in") or a.args[1] not in objects:
                continue
            dest = objects[a.args[1]]
            dxy = base_xy(dest)
            if dxy is None or a.args[1] in moved and a.predicate == "in":
                continue
            if a.predicate == "in" and dest.size_m is not None:  # anywhere on the tray's floor
                out[s] = (dxy, 0.5 * math.hypot(dest.size_m[0], dest.size_m[1]))
            elif a.predicate == "on" and a.args[1] not in moved:
                out[s] = (dxy, NEAR_M)
    return out


def reidentify(before: SymbolicState, after: Scene, after_state: SymbolicState, final_atoms: Iterable[Atom],
               moved: set[str]) -> tuple[Scene, list[str]]:
    """``after`` with objects whose class contradicts the robot's record renamed to the object they
    are; the notes say which (empty, and ``after`` unchanged, when the photo agrees with the record)."""
    want = Counter(class_of(o) for o in before.objects)
    have = Counter(class_of(o) for o in after_state.objects)
    lost = {k: n - have.get(k, 0) for k, n in want.items() if n > have.get(k, 0)}
    extra = {k: n - want.get(k, 0) for k, n in have.items() if n > want.get(k, 0)}
    if not lost or not extra:
        return after, []
    places = expected_places(before, final_atoms, moved)
    pool = [o for o in after_state.objects if class_of(o) in extra]
    renamed: dict[str, ObjectSymbol] = {}
    notes: list[str] = []
    for p in sorted(before.objects, key=lambda o: o.symbol):
        k = class_of(p)
        if lost.get(k, 0) <= 0 or p.symbol not in places:
            continue
        (ex, ey), radius = places[p.symbol]
        best: tuple[float, ObjectSymbol] | None = None
        for a in pool:
            axy = base_xy(a)
            if a.scene_id in renamed or not _same_kind(a, p) or extra.get(class_of(a), 0) <= 0 or axy is None:
                continue
            if p.symbol not in moved and not _same_floor(a, p):
                continue  # it stands where p stood, but higher up: on p, not p (the block put on it)
            d = math.hypot(axy[0] - ex, axy[1] - ey)
            if d <= radius and (best is None or d < best[0]):
                best = (d, a)
        if best is None:
            continue
        a = best[1]
        renamed[a.scene_id] = p
        lost[k] -= 1
        extra[class_of(a)] -= 1
        notes.append(f"{a.scene_id} looked like {(a.tag or a.type)!r} where {p.symbol} was left "
                     f"({100 * best[0]:.1f} cm away): taken as {p.symbol}")
    if not renamed:
        return after, []
    for n in notes:
        log.info("re-identified: %s", n)
    return after.model_copy(update={"objects": tuple(retagged(after.objects, renamed))}), notes


def retagged(objects: Iterable[SceneObject], known: dict[str, ObjectSymbol]) -> list[SceneObject]:
    """``objects``, those whose id ``known`` maps given that known object's tag, description and colour."""
    out = []
    for o in objects:
        k = known.get(o.id)
        if k is not None:
            attrs = o.attributes.model_copy(update={"color": k.color})
            o = o.model_copy(update={"tag": k.tag, "description": k.description or o.description, "attributes": attrs})
        out.append(o)
    return out


def carry_goal(goal_atoms: Iterable[Atom], before: SymbolicState, after: SymbolicState) -> tuple[Atom, ...] | None:
    """The goal of ``before``'s photo in the symbols of ``after``'s (None when an object it names has
    no counterpart). Used when the instruction no longer grounds in a later photo — "the white block"
    can be hidden under the block stacked on it — while the task it was read as still stands.

    Destinations (trays, blocks below) map first, each to the one object of its class nearest where it
    was; a moved object then maps to an object of its class that already satisfies its atom, else to
    the nearest one of its class."""
    atoms = list(goal_atoms)
    objs_b = {o.symbol: o for o in before.objects}
    by_class: dict[ClassKey, list[ObjectSymbol]] = {}
    for o in after.objects:
        by_class.setdefault(class_of(o), []).append(o)
    used: set[str] = set()
    mapping: dict[str, str] = {}

    def nearest(p: ObjectSymbol, cands: list[ObjectSymbol]) -> ObjectSymbol:
        pxy = base_xy(p)
        if pxy is None:
            return cands[0]
        return min(cands, key=lambda c: math.inf if base_xy(c) is None else math.dist(pxy, base_xy(c) or pxy))

    def take(sym: str, prefer: Iterable[str] = ()) -> bool:
        if sym in mapping:
            return True
        p = objs_b.get(sym)
        if p is None:  # a region or another non-object symbol keeps its name
            mapping[sym] = sym
            return True
        cands = [c for c in by_class.get(class_of(p), []) if c.symbol not in used]
        if not cands:
            return False
        pre = [c for c in cands if c.symbol in set(prefer)]
        c = (pre or [nearest(p, cands)])[0]
        mapping[sym] = c.symbol
        used.add(c.symbol)
        return True

    for a in atoms:
        if len(a.args) == 2 and not take(a.args[1]):
            return None
    have = set(after.atoms)
    for a in atoms:
        s = a.args[0]
        if s in mapping:
            continue
        ok = [c.symbol for c in after.objects
              if Atom(predicate=a.predicate, args=(c.symbol, *(mapping[x] for x in a.args[1:]))) in have]
        if not take(s, ok):
            return None
    return tuple(Atom(predicate=a.predicate, args=tuple(mapping[x] for x in a.args)) for a in atoms)
