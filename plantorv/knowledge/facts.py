"""Scene → clingo facts → derived relations → the :class:`SymbolicState` planning consumes.

:func:`build_kb` does the whole derivation and keeps every intermediate (symbol table, fact text,
all shown atoms) for ``plantorv facts`` / ``explain``; :func:`build_state` is the planning entry point.
Geometry is written as integer millimetres (clingo integers are 32-bit and exact); the rules and
their tolerances are in ``plantorv/domains/relations.lp``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from plantorv.errors import KnowledgeError
from plantorv.knowledge.asp import AspResult, default_consts, no_gc, solve
from plantorv.knowledge.geometry import (
    WorkFrame,
    between_regions,
    estimate_table_z,
    object_source_position,
    work_frame,
)
from plantorv.knowledge.state import PREDICATES, Arm, Atom, ObjectSymbol, ObjectType, Region, SymbolicState
from plantorv.knowledge.symbols import SymbolTable, slug
from plantorv.knowledge.vocab import color_of, type_of
from plantorv.logs import get_logger
from plantorv.model.base import Vec3
from plantorv.model.scene import Scene, SceneObject

log = get_logger("knowledge")

# Static relations kept next to the state (not planning fluents).
DERIVED = ("between", "matching", "fits_gripper", "depth_confident", "reachable", "graspable", "unlocated",
           "inconsistent")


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

    def derived(self, predicate: str | None = None) -> list[Atom]:
        return [_atom(n, a) for n, a in self.result.atoms if predicate is None or n == predicate]

    def object_facts(self, symbol: str) -> ObjectFacts:
        for o in self.objects:
            if o.symbol == symbol:
                return o
        raise KeyError(symbol)

    def text(self) -> str:
        """Facts and derived atoms as one clingo-readable program (what ``plantorv facts`` prints)."""
        lines = ["% plantorv facts", self.facts.rstrip(), "", "% derived by plantorv/domains/relations.lp"]
        lines += [f"{a}." for a in self.derived()]
        return "\n".join(lines) + "\n"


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
    with no_gc():  # up to a million atoms at 10k-object scenes
        all_atoms = [_atom(n, a) for n, a in result.atoms]
    state = SymbolicState(
        objects=symbols, regions=regions, arms=arms,
        atoms=tuple(a for a in all_atoms if a.predicate in PREDICATES),
        derived=tuple(a for a in all_atoms if a.predicate in DERIVED),
        frame=frame.name,
    )
    log.info("knowledge base: %d objects, %d regions, %d atoms", len(symbols), len(regions), len(result.atoms))
    return KnowledgeBase(scene, table, frame, table_z_mm, tuple(objs), facts, result, state, merged)


def build_state(scene: Scene, *, arms: tuple[Arm, ...] | None = None) -> SymbolicState:
    """The scene as symbols and initial atoms (in/on/on_table/clear/at_region) for planning."""
    return build_kb(scene, arms=arms).state
