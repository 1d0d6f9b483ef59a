"""Planner backends for the registry (kind ``planner``): the portfolio and each unified-planning engine.

Constructing one imports nothing heavy; the engine is imported only when :meth:`plan` runs. The solve loop,
``plantorv plan`` and the API make their planner here (:func:`make_planner`), so a planner registered at
run time is used like the shipped ones.
"""

from __future__ import annotations

from typing import ClassVar

from plantorv.backend import Backend
from plantorv.model.plan import Plan
from plantorv.model.symbolic import Goal, SymbolicState
from plantorv.planning import engines


class EnginePlanner(Backend):
    engine: ClassVar[str] = "auto"

    def __init__(self, timeout_s: float = 60.0, domain: str = "auto", arms: int | None = None) -> None:
        self.timeout_s = timeout_s
        self.domain = domain
        self.arms = arms

    @classmethod
    def check_available(cls) -> str | None:
        if cls.engine == "auto":
            if not any(engines.installed(e) for e in engines.PORTFOLIO):
                return f"no planning engine loads; lpg is {engines.load_error('lpg')}"
            return None
        return engines.load_error(cls.engine)

    def plan(self, state: SymbolicState, goal: Goal, scene_file: str | None = None) -> Plan:
        from plantorv.planning.solve import plan_goal

        return plan_goal(
            state, goal, planner=self.engine, timeout_s=self.timeout_s, domain=self.domain, arms=self.arms,
            scene_file=scene_file,
        )


class AutoPlanner(EnginePlanner):
    """LPG first, Tamer joins after 1 s (both at once on tiny problems); the first validated plan wins."""

    engine = "auto"


class LpgPlanner(EnginePlanner):
    engine = "lpg"


class LpgQualityPlanner(EnginePlanner):
    engine = "lpg-quality"


class TamerPlanner(EnginePlanner):
    engine = "tamer"


class AriesPlanner(EnginePlanner):
    engine = "aries"


def make_planner(name: str, *, timeout_s: float = 60.0, domain: str = "auto", arms: int | None = None) -> EnginePlanner:
    """The ``planner`` backend ``name`` from the registry (the shipped engines, or one registered at run
    time), constructed with the run's bounds; ``plan(state, goal, scene_file)`` solves."""
    from plantorv import registry

    planner: EnginePlanner = registry.load("planner", name)(timeout_s=timeout_s, domain=domain, arms=arms)
    return planner


def check_planner(name: str) -> None:
    """Refuse an unknown planner, or one that cannot run here, naming why (imports the engine)."""
    from plantorv import registry
    from plantorv.errors import BackendUnavailableError

    why = registry.availability(registry.get_spec("planner", name))
    if why is not None:
        raise BackendUnavailableError(f"planner {name!r} cannot run: {why}")
