"""Scene → clingo facts → derived relations → the :class:`SymbolicState` planning consumes.

:func:`build_kb` does the whole derivation and keeps every intermediate (symbol table, fact text,
all shown atoms) for ``plantorv facts`` / ``explain``; :func:`build_state` is the planning entry point.
Geometry is written as integer millimetres (clingo integers are 32-bit and exact); the rules and
their tolerances are in ``plantorv/domains/relations.lp``. Whether a tray has room for one more object
(``room/1``) is a grid search over its floor, done in Python by :mod:`plantorv.knowledge.spots`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from plantorv.errors import KnowledgeError
from plantorv.geometry import placing
from plantorv.geometry.footprint import Footprint
from plantorv.knowledge import spots
from plantorv.knowledge.asp import AspResult, default_consts, no_gc, solve
from plantorv.knowledge.geometry import (
    WorkFrame,
    between_regions,
    estimate_table_z,
    object_source_position,
    work_frame,
)
from plantorv.knowledge.symbols import SymbolTable, slug
from plantorv.knowledge.vocab import color_of, type_of
from plantorv.logs import get_logger
from plantorv.model.base import Vec3
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import (
    PREDICATES,
    ROOM_KNOWN,
    Arm,
    Atom,
    ObjectSymbol,
    ObjectType,
    Region,
    SymbolicState,
)

log = get_logger("knowledge")

# Static relations kept next to the state (not planning fluents).
DERIVED = ("between", "matching", "fits_gripper", "depth_confident", "reachable", "graspable", "unlocated",
           "inconsistent")
# room_known(T) (state.ROOM_KNOWN): room(T) was measured for tray T, so its absence means T is full (static,
# in `derived`). Trays without it (no geometry, no graspable object to measure with) are unlimited to planning.


@dataclass(frozen=True)
class ObjectFacts:
    """One object as the knowledge base sees it (work-frame millimetres)."""

    symbol: str
    obj: SceneObject
    type: ObjectType
    color: str | None
    size_class: str | None
    center_mm: tuple[int, int, int] | None
    size_mm: tuple[int, int, int] | None
    source_position_m: Vec3 | None  # in the scene's own frame (base or camera)

    @property
    def bottom_mm(self) -> int | None:
        if self.center_mm is None or self.size_mm is None:
            return None
        return self.center_mm[2] - self.size_mm[2] // 2


@dataclass(frozen=True)
class KnowledgeBase:
    scene: Scene
    table: SymbolTable
    frame: WorkFrame
    table_z_mm: int
    objects: tuple[ObjectFacts, ...]
    facts: str
    result: AspResult
    state: SymbolicState
    consts: dict[str, int] = field(default_factory=dict)
    rooms: dict[str, bool] = field(default_factory=dict)  # tray → has room (trays that were measured)
    room_footprint_m: tuple[float, float] | None = None  # the typical object room was measured for
    # tray → the footprint its room was decided by, where not the typical one (trays whose turn is known)
    room_sizes: dict[str, tuple[float, float]] = field(default_factory=dict)

    def derived(self, predicate: str | None = None) -> list[Atom]:
        return [_atom(n, a) for n, a in self.result.atoms if predicate is None or n == predicate]

    def object_facts(self, symbol: str) -> ObjectFacts:
        for o in self.objects:
            if o.symbol == symbol:
                return o
        raise KeyError(symbol)

    def _room_size(self, tray: str) -> str:
        return _size_note(self.room_sizes.get(tray))

    def text(self) -> str:
        """Facts and derived atoms as one clingo-readable program (what ``plantorv facts`` prints)."""
        lines = ["% plantorv facts", self.facts.rstrip(), "", "% derived by plantorv/domains/relations.lp"]
        lines += [f"{a}." for a in self.derived()]
        if self.room_footprint_m is not None:
            fl, fs = (round(v * 1000) for v in self.room_footprint_m)
            lines += ["", f"% computed by plantorv/knowledge/spots.py: free floor for a {fl}x{fs} mm object "
                      "and the 2F-85's fingers"]
            lines += [f"{ROOM_KNOWN}({t})." + (f" room({t})." if ok else "") + self._room_size(t) for t, ok in self.rooms.items()]
        return "\n".join(lines) + "\n"


def _size_note(fp: tuple[float, float] | None) -> str:
    return f"  % measured for a {round(fp[0] * 1000)}x{round(fp[1] * 1000)} mm object" if fp else ""


def _atom(name: str, args: tuple[str | int, ...]) -> Atom:
    return Atom(predicate=name, args=tuple(str(a) for a in args))


def _mm(x: float) -> int:
    return int(round(x * 1000.0))


def _quote(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", " ") + '"'


def _size_class(obj: SceneObject, size_mm: tuple[int, int, int] | None) -> str | None:
    if obj.attributes.size_class:
        return slug(obj.attributes.size_class)
    if size_mm is None:
        return None
    widest = max(size_mm[0], size_mm[1])
    return "small" if widest < 50 else "large" if widest > 120 else "medium"


def _object_facts(scene: Scene, frame: WorkFrame, table: SymbolTable) -> list[ObjectFacts]:
    out = []
    for obj in scene.objects:
        src = object_source_position(obj, scene, frame)
        center = size = None
        if src is not None:
            c = frame.point(src)
            center = (_mm(c[0]), _mm(c[1]), _mm(c[2]))
        if obj.size_m is not None:
            e = frame.extent(obj.size_m)
            size = (max(_mm(e[0]), 1), max(_mm(e[1]), 1), max(_mm(e[2]), 1))
        if center is not None and size is None:
            size = (1, 1, 1)  # a point: still locatable, but nothing fits inside or on it
        typ = type_of(obj.tag, obj.attributes.shape, obj.description)
        color = obj.attributes.color and color_of(obj.attributes.color) or color_of(obj.tag, obj.description)
        if obj.attributes.color and color is None:
            color = slug(obj.attributes.color)
        out.append(ObjectFacts(table.symbol(obj.id), obj, typ, color, _size_class(obj, size), center, size, src))
    return out


def _facts_text(objs: list[ObjectFacts], frame: WorkFrame, table_z_mm: int, arms: tuple[Arm, ...],
                regions: list[tuple[str, str, str, int, int, int]]) -> str:
    lines = [f"frame({frame.name}).", f"table_z({table_z_mm})."]
    for o in objs:
        s = o.symbol
        parts = [f"object({s}).", f"type({s},{o.type}).", f"tag({s},{_quote(o.obj.tag)})."]
        if o.color:
            parts.append(f"color({s},{o.color}).")
        if o.size_class:
            parts.append(f"size_class({s},{o.size_class}).")
        if o.center_mm is not None and o.size_mm is not None:
            parts.append("pos({},{},{},{}).".format(s, *o.center_mm))
            parts.append("size({},{},{},{}).".format(s, *o.size_mm))
        if o.obj.footprint_m is not None:
            parts.append(f"grip_width({s},{max(1, _mm(min(o.obj.footprint_m)))}).")
        if o.obj.depth_spread_mm is not None:
            parts.append(f"spread({s},{int(round(o.obj.depth_spread_mm))}).")
        parts.append(f"confidence({s},{int(round(o.obj.confidence * 100))}).")
        lines.append(" ".join(parts))
    for a in arms:
        b = frame.point(a.base_position_m) if frame.name == "base" else np.zeros(3)
        lines.append(
            f"arm({a.symbol}). arm_base({a.symbol},{_mm(b[0])},{_mm(b[1])},{_mm(b[2])}). "
            f"arm_reach({a.symbol},{_mm(a.reach_m)},{_mm(a.min_reach_m)})."
        )
    for sym, t1, t2, x, y, r in regions:
        lines.append(
            f"region({sym}). region_between({sym},{t1},{t2}). region_center({sym},{x},{y}). region_radius({sym},{r})."
        )
    return "\n".join(lines) + "\n"


def build_kb(scene: Scene, *, arms: tuple[Arm, ...] | None = None, consts: Mapping[str, int] | None = None) -> KnowledgeBase:
    """Symbols, facts and every relation clingo derives for ``scene``."""
    if not scene.objects:
        raise KnowledgeError("the scene has no objects; nothing to reason about (check the perception labels)")
    arms = arms if arms is not None else (Arm(),)
    merged = {**default_consts(), **dict(consts or {})}
    frame = work_frame(scene)
    table = SymbolTable.build([(o.id, o.tag or o.description) for o in scene.objects], taken=[a.symbol for a in arms])
    objs = _object_facts(scene, frame, table)
    if frame.table_z_m is not None:
        table_z_mm = _mm(frame.table_z_m)
    else:
        bottoms = [b / 1000.0 for o in objs if (b := o.bottom_mm) is not None]
        table_z_mm = _mm(estimate_table_z(bottoms, merged["z_tol_mm"] / 1000.0))
    trays = [(o.symbol, np.array(o.center_mm) / 1000.0, np.array(o.size_mm) / 1000.0)
             for o in objs if o.type == "tray" and o.center_mm is not None and o.size_mm is not None]
    geoms = between_regions(trays, table_z_mm / 1000.0)
    facts = _facts_text(
        objs, frame, table_z_mm, arms,
        [(g.symbol, g.refs[0], g.refs[1], _mm(g.center[0]), _mm(g.center[1]), _mm(g.radius)) for g in geoms],
    )
    result = solve(facts, consts=consts)
    if not result.satisfiable:
        raise KnowledgeError("the relation rules have no model for this scene; report this as a bug")
    graspable = {str(a[0]) for a in result.by_name("graspable", 1)}
    confident = {str(a[0]) for a in result.by_name("depth_confident", 1)}
    symbols = tuple(
        ObjectSymbol(
            symbol=o.symbol, scene_id=o.obj.id, type=o.type, tag=o.obj.tag, description=o.obj.description, color=o.color, size_class=o.size_class,
            position_m=o.source_position_m, frame=frame.name, size_m=o.obj.size_m,
            graspable=o.symbol in graspable, depth_confident=o.symbol in confident,
        )
        for o in objs
    )
    regions = tuple(
        Region(symbol=g.symbol, kind="between", refs=g.refs, center_m=frame.back(g.center), radius_m=g.radius)
        for g in geoms
    )
    reference = _room_footprint(objs, graspable)
    with no_gc():  # up to a million atoms at 10k-object scenes
        all_atoms = [_atom(n, a) for n, a in result.atoms]
        sizes: dict[str, tuple[float, float]] = {}
        rooms = _rooms(objs, reference, merged, _room_candidates(objs, graspable), sizes) if reference is not None else {}
    state = SymbolicState(
        objects=symbols, regions=regions, arms=arms,
        atoms=tuple(a for a in all_atoms if a.predicate in PREDICATES)
        + tuple(Atom(predicate="room", args=(t,)) for t, ok in rooms.items() if ok),
        derived=tuple(a for a in all_atoms if a.predicate in DERIVED)
        + tuple(Atom(predicate=ROOM_KNOWN, args=(t,)) for t in rooms),
        frame=frame.name,
    )
    log.info("knowledge base: %d objects, %d regions, %d atoms", len(symbols), len(regions), len(result.atoms))
    return KnowledgeBase(scene, table, frame, table_z_mm, tuple(objs), facts, result, state, merged, rooms, reference, sizes)


def _footprint_m(o: ObjectFacts) -> tuple[float, float] | None:
    if o.obj.footprint_m is not None:
        return (max(o.obj.footprint_m), min(o.obj.footprint_m))
    if o.size_mm is None:
        return None
    return (max(o.size_mm[:2]) / 1000.0, min(o.size_mm[:2]) / 1000.0)


def _room_footprint(objs: list[ObjectFacts], graspable: set[str]) -> tuple[float, float] | None:
    """Room is measured for the scene's typical object: the median footprint of what can be moved."""
    fps = [fp for o in objs if o.symbol in graspable and (fp := _footprint_m(o)) is not None]
    return spots.typical_footprint(fps)


ROOM_CANDIDATES = 4  # largest distinct footprints a turned tray's room is measured for


def _room_candidates(objs: list[ObjectFacts], graspable: set[str]) -> list[tuple[ObjectFacts, tuple[float, float], float | None]]:
    """Graspable objects with a footprint, largest first (by area, then sides): what may enter a tray."""
    out = [(o, fp, float(o.obj.size_m[2]) if o.obj.size_m is not None else None)
           for o in objs if o.symbol in graspable and (fp := _footprint_m(o)) is not None]
    return sorted(out, key=lambda c: (-c[1][0] * c[1][1], -c[1][0], c[0].symbol))


def _rooms(objs: list[ObjectFacts], footprint: tuple[float, float], consts: Mapping[str, int],
           candidates: list[tuple[ObjectFacts, tuple[float, float], float | None]],
           sizes: dict[str, tuple[float, float]]) -> dict[str, bool]:
    """tray → whether its floor has a free spot (and finger room) for one more object, given what is in it:
    execution's own tray search (:func:`plantorv.geometry.placing.tray_search`) for each of the largest
    objects not in it that fit it when empty (an object that never fits does not make it full), so that
    room(T) holds only when execution can put any of them there (``sizes`` gets the deciding one); for
    ``footprint``, the scene's typical object, when none of them fits. A tray whose turn is unknown is
    searched on the floor it has under either reading of its box (:func:`spots.unturned_tray`)."""
    boxed = [(o, c, e) for o in objs if (c := o.center_mm) is not None and (e := o.size_mm) is not None]
    trays = sorted(((o, c, e) for o, c, e in boxed if o.type == "tray"), key=lambda t: t[0].symbol)
    if not trays:
        return {}
    # movable boxes (mm) hashed by ROOM_CELL_MM cells, so each tray looks only at its neighbours
    movers = [(o, c, e) for o, c, e in boxed if o.type not in ("tray", "robot")]
    cells: dict[tuple[int, int], list[int]] = {}
    for i, (_, c, e) in enumerate(movers):
        for key in _cells(c, e):
            cells.setdefault(key, []).append(i)
    return {t.symbol: _room((t, tc, te), [tr for tr in trays if tr[0] is not t], movers, cells, candidates, footprint, sizes)
            for t, tc, te in trays}


ROOM_NEAR_MM = 60  # objects this close to a tray's box can touch the fingers over its rim

Boxed = tuple[ObjectFacts, tuple[int, int, int], tuple[int, int, int]]


def _tray_geometry(t: Boxed) -> tuple[placing.Tray, float, float]:
    """A tray's outline (work frame, metres), floor and rim heights: its turned footprint when perception
    measured the turn, else the floor it has under either reading of its box."""
    o = t[0].obj
    x, y, z, sx, sy, h = _metres(t)
    if o.footprint_m is not None and o.footprint_yaw_rad is not None and o.position_base_m is not None:
        tray = placing.Tray(x, y, max(o.footprint_m), min(o.footprint_m), o.footprint_yaw_rad)
    else:
        tray = spots.unturned_tray((x, y), (sx, sy), o.footprint_m)
    return tray, z - h / 2.0 + placing.TRAY_WALL_M, z + h / 2.0


def _solid(t: Boxed) -> tuple[placing.Box, tuple[float, float, float, float]]:
    """An object's outline and top height (work frame), and its box (x0, y0, x1, y1)."""
    o = t[0]
    x, y, z, sx, sy, h = _metres(t)
    yaw = o.obj.footprint_yaw_rad if _in_base(o) else None  # a turn is a base-frame one
    outline = spots.object_outline((x, y), (sx, sy), o.obj.footprint_m, yaw, o.type == "cylinder")
    return placing.Box(outline, z + h / 2.0), (x - sx / 2.0, y - sy / 2.0, x + sx / 2.0, y + sy / 2.0)


def _in_base(o: ObjectFacts) -> bool:
    return o.obj.position_base_m is not None and o.obj.size_m is not None


def _metres(t: Boxed) -> tuple[float, float, float, float, float, float]:
    """Centre (x, y, z) and box sides (x, y, z) in metres: the base-frame box when the scene has one (the
    work frame is the base frame then), else the work-frame box (whole millimetres)."""
    o, c, e = t
    if _in_base(o):
        assert o.obj.position_base_m is not None and o.obj.size_m is not None
        (x, y, z), (sx, sy, sz) = o.obj.position_base_m, o.obj.size_m
        return float(x), float(y), float(z), float(sx), float(sy), float(sz)
    return c[0] / 1000.0, c[1] / 1000.0, c[2] / 1000.0, e[0] / 1000.0, e[1] / 1000.0, e[2] / 1000.0


def _room(t: Boxed, other_trays: list[Boxed], movers: list[Boxed], cells: Mapping[tuple[int, int], list[int]],
          candidates: list[tuple[ObjectFacts, tuple[float, float], float | None]],
          footprint: tuple[float, float], sizes: dict[str, tuple[float, float]]) -> bool:
    """Execution's tray search (plantorv.geometry.placing) on the scene's outlines, for one tray."""
    tray, floor_z, rim_z = _tray_geometry(t)
    walls = spots.tray_obstacles(tray, floor_z, rim_z)
    obs: list[placing.Box] = list(walls)
    x, y = tray.cx, tray.cy
    reach = max(tray.length_m, t[2][0] / 1000.0, t[2][1] / 1000.0) / 2.0 + ROOM_NEAR_MM / 1000.0

    def near(box: tuple[float, float, float, float]) -> bool:
        return box[0] < x + reach and box[2] > x - reach and box[1] < y + reach and box[3] > y - reach

    span = int(2000 * reach) + 1
    idx = sorted({i for key in _cells((_mm(x), _mm(y), 0), (span, span, 0)) for i in cells.get(key, ())})
    for i in idx:
        solid, box = _solid(movers[i])
        if near(box):
            obs.append(solid)
    for other in other_trays:  # a neighbouring tray's walls, for fingers reaching over the rim
        if near(_solid(other)[1]):
            ot, oz, orim = _tray_geometry(other)
            obs.extend(spots.tray_obstacles(ot, oz, orim))
    outline = Footprint(x, y, tray.length_m / 2.0, tray.width_m / 2.0, tray.yaw_rad, False)
    seen: set[tuple[tuple[float, float], float | None]] = set()
    tried = 0
    for c, fp, height in candidates:
        pos = _metres((c, c.center_mm, c.size_mm)) if c.center_mm is not None and c.size_mm is not None else None
        if (fp, height) in seen or (pos is not None and outline.contains_point(pos[0], pos[1])):
            continue  # already measured, or already in this tray
        seen.add((fp, height))
        if not spots.room_in_tray(tray, floor_z, walls, fp, height):
            continue  # never fits this tray, even empty
        sizes[t[0].symbol] = fp
        if not spots.room_in_tray(tray, floor_z, obs, fp, height):
            return False
        tried += 1
        if tried >= ROOM_CANDIDATES:
            break
    if tried:
        return True
    return spots.room_in_tray(tray, floor_z, obs, footprint, None)  # nothing graspable fits it: the typical object


ROOM_CELL_MM = 250  # spatial hash cell of _rooms: speed only, answers do not depend on it


def _cells(c: tuple[int, int, int], e: tuple[int, int, int]) -> list[tuple[int, int]]:
    x0, x1 = (c[0] * 2 - e[0]) // (2 * ROOM_CELL_MM), (c[0] * 2 + e[0]) // (2 * ROOM_CELL_MM)
    y0, y1 = (c[1] * 2 - e[1]) // (2 * ROOM_CELL_MM), (c[1] * 2 + e[1]) // (2 * ROOM_CELL_MM)
    return [(x, y) for x in range(x0, x1 + 1) for y in range(y0, y1 + 1)]


def build_state(scene: Scene, *, arms: tuple[Arm, ...] | None = None) -> SymbolicState:
    """The scene as symbols and initial atoms (in/on/on_table/clear/at_region) for planning."""
    return build_kb(scene, arms=arms).state
