"""plantorv: one RGB-D photo and one sentence to a robot acting on a tabletop.

Layers, left to right (no layer imports one to its right; the CLI wires them):

- :mod:`plantorv.perception` — RGB-D frame → grounded object set (:class:`plantorv.model.Scene`)
- :mod:`plantorv.knowledge` — scene → clingo facts and relations; instruction → goal atoms
- :mod:`plantorv.planning` — facts + goal → PDDL 2.1 temporal problem → validated plan
- :mod:`plantorv.execution` — plan → py_trees behaviour tree → UR3 + Robotiq 2F-85

Shared by all: :mod:`plantorv.model` (frozen value types), :mod:`plantorv.io` (files),
:mod:`plantorv.errors`, :mod:`plantorv.registry`. :mod:`plantorv.sim` is the embedded synthetic world.

A script needs only this package: ``plantorv.perceive``, ``facts``, ``parse_goal``, ``plan``,
``compile_tree``, ``make_robot``, ``execute`` and ``solve`` (:mod:`plantorv.api`, loaded on first use so
``import plantorv`` stays light).
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

__all__ = [
    "PlantorvError", "compile_tree", "demo_world", "execute", "facts", "load_frame", "make_robot",
    "parse_goal", "perceive", "plan", "render_frame", "solve",
]


def __getattr__(name: str) -> Any:
    if name == "PlantorvError":
        from plantorv.errors import PlantorvError

        return PlantorvError
    if name in __all__:
        from plantorv import api

        return getattr(api, name)
    raise AttributeError(f"module 'plantorv' has no attribute {name!r}")
