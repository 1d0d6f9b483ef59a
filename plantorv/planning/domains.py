"""The shipped PDDL domains: where they live, how they are read, and which one a goal needs.

The ``.pddl`` files in :mod:`plantorv.domains` are the source of truth. They are read (cached per
process) by :mod:`plantorv.planning.pddl_model`, which builds the same unified-planning model as the
stock ``PDDLReader`` in milliseconds (a test checks both write identical PDDL), and every problem is a
clone of the read domain with objects, initial state and goal added: what is solved is what is written.
"""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from plantorv.errors import PlanningError
from plantorv.model.symbolic import Atom, SymbolicState

DOMAINS = ("tray-sorting", "stacking", "tabletop")
STACK_PREDICATES = frozenset({"on", "on_table", "clear"})


def domain_text(name: str) -> str:
    if name not in DOMAINS:
        raise PlanningError(f"unknown domain {name!r}; choose one of: {', '.join(DOMAINS)} (or auto)")
    return resources.files("plantorv.domains").joinpath(f"{name}.pddl").read_text(encoding="utf-8")


@cache
def _parsed(name: str) -> Any:
    from plantorv.planning.pddl_model import read_domain

    return read_domain(domain_text(name))


def parsed_domain(name: str) -> Any:
    """A fresh ``unified_planning.model.Problem`` holding the domain (no objects, no goals)."""
    return _parsed(name).clone()


def domain_path(name: str) -> Path:
    """A filesystem path of the domain file (package data is a plain directory when installed)."""
    domain_text(name)  # validates the name
    return Path(str(resources.files("plantorv.domains").joinpath(f"{name}.pddl")))


def choose_domain(state: SymbolicState, goal_atoms: tuple[Atom, ...], relevant: set[str]) -> str:
    """The smallest domain that can express the goal from this initial state.

    Trays only (and no relevant object stacked) → ``tray-sorting``; stacks only (no relevant object in
    a tray) → ``stacking``; anything else (regions, mixed goals) → ``tabletop``.
    """
    preds = {a.predicate for a in goal_atoms}
    stacked = {x for a in state.atoms if a.predicate == "on" for x in a.args}
    in_tray = {a.args[0] for a in state.atoms if a.predicate == "in"}
    if preds <= {"in"} and not (relevant & stacked):
        return "tray-sorting"
    if preds <= STACK_PREDICATES and not (relevant & in_tray):
        return "stacking"
    return "tabletop"
