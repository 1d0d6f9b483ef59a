"""plantorv: one RGB-D photo and one sentence to a robot acting on a tabletop.

Layers, left to right (no layer imports one to its right; the CLI wires them):

- :mod:`plantorv.perception` — RGB-D frame → grounded object set (:class:`plantorv.model.Scene`)
- :mod:`plantorv.knowledge` — scene → clingo facts and relations; instruction → goal atoms
- :mod:`plantorv.planning` — facts + goal → PDDL 2.1 temporal problem → validated plan
- :mod:`plantorv.execution` — plan → py_trees behaviour tree → UR3 + Robotiq 2F-85

Shared by all: :mod:`plantorv.model` (frozen value types), :mod:`plantorv.io` (files),
:mod:`plantorv.errors`, :mod:`plantorv.registry`. :mod:`plantorv.sim` is the embedded synthetic world.
"""

__version__ = "0.1.0"
