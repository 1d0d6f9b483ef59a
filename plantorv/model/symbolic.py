"""What the knowledge layer hands to planning: symbols, the symbolic initial state, and a goal.

This is the seam between :mod:`plantorv.knowledge` and :mod:`plantorv.planning` (which may import it;
the reverse never happens). Symbols are PDDL- and ASP-safe names (lower case, ``[a-z][a-z0-9_]*``);
the symbol table maps them back to scene ids.

Predicates (initial state and goals) use this vocabulary:

- ``in(O, T)``         O rests inside tray T
- ``on(A, B)``         block A is stacked on B
- ``on_table(O)``      O stands on the table (not in a tray, not on a block)
- ``clear(O)``         nothing stands on O
- ``at_region(O, R)``  O stands on the table inside region R (e.g. ``between_<t1>_<t2>``)
- ``room(T)``          tray T has a free spot for one more typical object of the scene and the gripper's
                       fingers (initial state only, never a goal; see :mod:`plantorv.knowledge.spots`).
                       ``derived`` holds ``room_known(T)`` for every tray that was measured: a measured
                       tray without ``room(T)`` is full. Trays never measured are treated as unlimited.

:data:`GOAL_PREDICATES` are the ones a goal may use.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from plantorv.model.base import Frozen, Vec3

ObjectType = Literal["block", "tray", "cylinder", "box", "robot", "unknown"]
GOAL_PREDICATES = ("in", "on", "on_table", "clear", "at_region")
PREDICATES = (*GOAL_PREDICATES, "room")
ROOM_KNOWN = "room_known"  # derived: room(T) was measured for tray T


class Atom(Frozen):
    """A ground atom, e.g. ``Atom(predicate="in", args=("red_block", "blue_tray"))``."""

    predicate: str
    args: tuple[str, ...] = ()

    def __str__(self) -> str:
        return f"{self.predicate}({','.join(self.args)})" if self.args else self.predicate


class ObjectSymbol(Frozen):
    symbol: str
    scene_id: str
    type: ObjectType
    tag: str = ""
    description: str = ""
    color: str | None = None
    size_class: str | None = None
    position_m: Vec3 | None = None  # base frame when known, else camera frame
    frame: Literal["base", "camera"] = "base"
    size_m: Vec3 | None = None
    graspable: bool = False
    depth_confident: bool = True


class Region(Frozen):
    """A named area of the table a goal can refer to (e.g. between two trays)."""

    symbol: str
    kind: Literal["between", "left_of", "right_of", "front_of", "behind"] = "between"
    refs: tuple[str, ...] = ()
    center_m: Vec3
    radius_m: float = 0.05


class Arm(Frozen):
    symbol: str = "arm1"
    base_position_m: Vec3 = (0.0, 0.0, 0.0)
    reach_m: float = 0.5  # UR3 nominal reach
    min_reach_m: float = 0.12


class SymbolicState(Frozen):
    """The scene as symbols: objects, regions, arms and the true atoms of the initial state."""

    objects: tuple[ObjectSymbol, ...] = ()
    regions: tuple[Region, ...] = ()
    arms: tuple[Arm, ...] = (Arm(),)
    atoms: tuple[Atom, ...] = ()
    # Static relations clingo derived (matching, between, graspable, reachable, inconsistent, ...):
    # facts about the scene, not planning fluents.
    derived: tuple[Atom, ...] = ()
    frame: Literal["base", "camera"] = "base"  # frame of every position_m / center_m

    def object(self, symbol: str) -> ObjectSymbol:
        for o in self.objects:
            if o.symbol == symbol:
                return o
        raise KeyError(symbol)

    def holds(self, atom: Atom) -> bool:
        return atom in set(self.atoms)

    def region(self, symbol: str) -> Region:
        for r in self.regions:
            if r.symbol == symbol:
                return r
        raise KeyError(symbol)

    def has_derived(self, atom: Atom) -> bool:
        return atom in set(self.derived)


class Derivation(Frozen):
    """Why a goal atom is in the goal: the grammar rule or KB relation, and the phrases/atoms behind it."""

    atom: Atom
    rule: str  # e.g. "put NP in NP", "matching(O,T) → in(O,T)", "llm"
    phrases: tuple[str, ...] = ()  # the noun phrases that resolved to its arguments
    support: tuple[Atom, ...] = ()  # KB atoms that justified it (e.g. matching(red_block,red_tray))


class Goal(Frozen):
    """Goal atoms for an instruction, with how each noun phrase was resolved."""

    instruction: str
    atoms: tuple[Atom, ...]
    resolved: dict[str, str] = Field(default_factory=dict)  # noun phrase → symbol
    parser: str = "grammar"
    notes: tuple[str, ...] = ()
    derivations: tuple[Derivation, ...] = ()  # one per atom when the parser records it
    left_out: tuple[str, ...] = ()  # "yellow_block left out: no yellow tray"
