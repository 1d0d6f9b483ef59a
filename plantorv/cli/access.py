"""The knowledge base of a scene with access added: which objects their neighbours hem in.

Access is judged on the poses execution's belief starts from (:class:`plantorv.execution.targets.Belief`,
from the scene and its rig), so planning and the pick-time grasp search agree; knowledge holds the rule
(:mod:`plantorv.knowledge.access`). The CLI wires the two layers here.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from plantorv.model.scene import Scene


def knowledge_of(scene: Scene, **kw: Any) -> Any:
    """:func:`plantorv.knowledge.facts.build_kb` with ``hemmed``/``frees`` in its state."""
    from plantorv.knowledge.facts import build_kb
    from plantorv.perception.footprints import complete_footprints

    scene = complete_footprints(scene)  # a scene that came without turns: measured once, here
    kb = build_kb(scene, **kw)
    return replace(kb, state=state_with_access(scene, kb.state))


def state_with_access(scene: Scene, state: Any) -> Any:
    """``state`` with grasp access; ``scene`` is the one the state was built from (turns completed)."""
    from plantorv.execution.targets import Belief
    from plantorv.knowledge.access import with_access

    belief = Belief.from_scene(scene, {}, state)
    poses = {o.symbol: belief.poses[o.scene_id] for o in state.objects if o.scene_id in belief.poses}
    return with_access(state, poses)
