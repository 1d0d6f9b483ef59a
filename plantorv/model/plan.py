"""The plan file: what planning hands to execution (JSON via pydantic).

Execution never reads PDDL: each action carries its conditions and effects as atoms (PlanSys2-style
checks against the world state on the blackboard) and its motion as a list of :class:`MotionStep`,
so a behaviour tree can be built without knowing the domain's action names.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from plantorv.model.base import Frozen
from plantorv.model.symbolic import Atom, SymbolicState

PLAN_SCHEMA_VERSION = "plantorv.plan/1"


class MotionStep(Frozen):
    """One motion primitive of an action.

    ``pick`` takes ``object`` from where it is. ``place`` puts the held ``object`` on ``target``, whose
    ``target_kind`` says how: into a tray, on top of a block, on the table inside a region, or on the table.
    """

    kind: Literal["pick", "place"]
    object: str
    target: str | None = None
    target_kind: Literal["tray", "block", "region", "table"] | None = None


class PlanAction(Frozen):
    index: int
    name: str  # the PDDL action name
    parameters: tuple[str, ...]  # PDDL object names (= symbols)
    start: float = Field(ge=0.0)
    duration: float = Field(ge=0.0)
    arm: str | None = None
    steps: tuple[MotionStep, ...] = ()
    at_start: tuple[Atom, ...] = ()  # conditions checked when the action starts
    over_all: tuple[Atom, ...] = ()  # conditions that must hold while it runs
    at_end: tuple[Atom, ...] = ()  # conditions checked before it ends
    start_add: tuple[Atom, ...] = ()
    start_del: tuple[Atom, ...] = ()
    end_add: tuple[Atom, ...] = ()
    end_del: tuple[Atom, ...] = ()

    @property
    def end(self) -> float:
        return self.start + self.duration

    def label(self) -> str:
        return f"{self.name}({', '.join(self.parameters)})"


class Ordering(Frozen):
    """``before`` must end before ``after`` starts."""

    before: int
    after: int
    reason: Literal["causal", "resource", "threat"]
    detail: str = ""


class Plan(Frozen):
    schema_version: str = PLAN_SCHEMA_VERSION
    domain: str
    instruction: str = ""
    goal: tuple[Atom, ...] = ()
    engine: str = ""
    validated: bool = False
    makespan: float = 0.0
    actions: tuple[PlanAction, ...] = ()
    orderings: tuple[Ordering, ...] = ()
    state: SymbolicState = SymbolicState()  # the initial state the plan was made for
    symbols: dict[str, str] = Field(default_factory=dict)  # symbol → scene id
    # symbol → its name in domain.pddl / problem.pddl / plan.pddl, where it differs (a PDDL keyword, a domain name)
    pddl_names: dict[str, str] = Field(default_factory=dict)
    scene_file: str | None = None
    solve_time_s: float | None = None
    # A plan for a domain and problem the user brought (``plantorv plan --domain D --problem P``): the two
    # files; such a plan is for reading and validating, never for execution.
    user_pddl: tuple[str, str] | None = None
    classical: bool = False  # a sequential plan: each step one time unit

    @model_validator(mode="after")
    def _consistent(self) -> Plan:
        seen: set[int] = set()
        for a in self.actions:
            if a.index in seen:
                raise ValueError(f"duplicate action index {a.index}")
            seen.add(a.index)
        for o in self.orderings:
            if o.before not in seen or o.after not in seen:
                raise ValueError(f"ordering {o.before} -> {o.after} names an action the plan does not have")
        return self
