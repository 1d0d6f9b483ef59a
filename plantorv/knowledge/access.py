"""Access: can the open 2F-85 reach an object between its neighbours, and which neighbour would free it?

The same grasp search execution runs at pick time (:func:`plantorv.geometry.grasping.find_grasp`:
every yaw, every slide along the faces, every opening). An object (on the table, in a tray or on another
object) whose every grasp the open fingers would touch a neighbour or a tray wall with is ``hemmed``; a
neighbour the robot can move (on the table or in a tray), with nothing on it, whose removal leaves a
clear grasp ``frees`` it. Planning then moves that neighbour first (``grip_free`` in the ``tabletop``
domain) instead of finding out at execution. Objects in a tray hemmed by its walls, or by two neighbours at once, stay hemmed: no single
move frees them, and planning says so up front.

The poses are execution's (:class:`plantorv.execution.targets.Belief`, from the scene and its rig),
so the check and the pick-time search see the same outlines; the CLI wires the two
(:func:`with_access`). States in the camera frame (no ``T_base_camera``) are not checked.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from plantorv.geometry.grasping import ObjectPose, find_grasp, grasp_depth
from plantorv.knowledge.state import Atom, SymbolicState

HEMMED = "hemmed"  # derived: every grasp of the object is blocked by its neighbours
FREES = "frees"  # derived: frees(N, O): with N moved away, O has a clear grasp


def access_atoms(poses: Mapping[str, ObjectPose], movable: set[str], clear: set[str],
                 on_pairs: Iterable[tuple[str, str]] = ()) -> list[Atom]:
    """``hemmed(O)`` and ``frees(N, O)`` for the objects' poses by symbol: ``movable`` are the graspable
    symbols, ``clear`` those with nothing on them, ``on_pairs`` the (upper, lower) stacks: what stands on
    an object leaves before it is grasped."""
    upper = {y: x for x, y in on_pairs}

    def above(s: str) -> list[str]:
        out: list[str] = []
        while s in upper and upper[s] not in out:
            s = upper[s]
            out.append(s)
        return out

    by_id = {p.scene_id: s for s, p in poses.items()}
    out: list[Atom] = []
    for sym in sorted(movable & set(poses)):
        me = poses[sym]
        tip = me.top_m[2] - grasp_depth(me)
        up = tuple(poses[u].scene_id for u in above(sym) if u in poses)
        grasp, hits = find_grasp(me, poses.values(), tip, exclude=up)
        if grasp is not None or not hits:
            continue  # clear, or too wide for the stroke (graspable says so already)
        out.append(Atom(predicate=HEMMED, args=(sym,)))
        blockers = sorted({by_id[h.owner] for h in hits if h.owner in by_id and h.part == ""})
        for n in blockers:
            if n in movable and n in clear:  # on the table or in a tray; the domain has a freeing pick for each
                freed, _ = find_grasp(me, poses.values(), tip, exclude=(*up, poses[n].scene_id))
                if freed is not None:
                    out.append(Atom(predicate=FREES, args=(n, sym)))
    return out


def with_access(state: SymbolicState, poses: Mapping[str, ObjectPose]) -> SymbolicState:
    """``state`` with its ``hemmed``/``frees`` atoms computed from ``poses`` (by symbol; the poses
    execution's belief starts from, so that planning and the pick-time search agree)."""
    if state.frame != "base":
        return state
    movable = {o.symbol for o in state.objects if o.graspable}
    clear = {a.args[0] for a in state.atoms if a.predicate == "clear"}
    on_pairs = [(a.args[0], a.args[1]) for a in state.atoms if a.predicate == "on"]
    kept = tuple(a for a in state.derived if a.predicate not in (HEMMED, FREES))
    return state.model_copy(update={"derived": kept + tuple(access_atoms(poses, movable, clear, on_pairs))})
