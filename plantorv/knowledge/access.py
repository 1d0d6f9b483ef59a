"""Access: can the open 2F-85 reach an object between its neighbours, and which neighbour would free it?

The same grasp search execution runs at pick time (:func:`plantorv.geometry.grasping.find_grasp`:
every yaw, every slide along the faces, every opening). An object (on the table, in a tray or on another
object) whose every grasp the open fingers would touch a neighbour or a tray wall with is ``hemmed``; a
neighbour the robot can move (on the table or in a tray), with nothing on it, whose removal leaves a
clear grasp ``frees`` it. Planning then moves that neighbour first (``grip_free`` in the ``tabletop``
domain) instead of finding out at execution. When no single neighbour frees it but two do (an object
between two others), ``opens(N, M, O)`` says so, in both orders: with ``N`` moved away, moving ``M``
frees ``O``. Objects hemmed by a tray's walls, or by what cannot move, stay hemmed, and planning says so
up front.

The poses are execution's (:class:`plantorv.execution.targets.Belief`, from the scene and its rig),
so the check and the pick-time search see the same outlines; the CLI wires the two
(:func:`with_access`). States in the camera frame (no ``T_base_camera``) are not checked.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from plantorv.geometry.grasping import ObjectPose, Obstacle, find_grasp, grasp_depth
from plantorv.model.symbolic import Atom, SymbolicState

HEMMED = "hemmed"  # derived: every grasp of the object is blocked by its neighbours
FREES = "frees"  # derived: frees(N, O): with N moved away, O has a clear grasp
OPENS = "opens"  # derived: opens(N, M, O): no one neighbour frees O; with N, then M moved away it has a clear grasp


def access_atoms(poses: Mapping[str, ObjectPose], movable: set[str], clear: set[str],
                 on_pairs: Iterable[tuple[str, str]] = ()) -> list[Atom]:
    """``hemmed(O)``, ``frees(N, O)`` and ``opens(N, M, O)`` for the objects' poses by symbol: ``movable``
    are the graspable symbols, ``clear`` those with nothing on them, ``on_pairs`` the (upper, lower)
    stacks: what stands on an object leaves before it is grasped."""
    upper = {y: x for x, y in on_pairs}

    def above(s: str) -> list[str]:
        out: list[str] = []
        while s in upper and upper[s] not in out:
            s = upper[s]
            out.append(s)
        return out

    out: list[Atom] = []
    for sym in sorted(movable & set(poses)):
        movers = {poses[n].scene_id: n for n in movable & clear & set(poses) if n != sym}
        up = tuple(poses[u].scene_id for u in above(sym) if u in poses)
        out += _Freeing(poses[sym], list(poses.values()), up, movers).atoms(sym)
    return out


class _Freeing:
    """Which neighbours of one object, moved away, leave a clear grasp of it: one, else two."""

    def __init__(self, me: ObjectPose, poses: list[ObjectPose], up: tuple[str, ...], movers: dict[str, str]) -> None:
        self.me, self.poses, self.up, self.movers = me, poses, up, movers  # movers: scene id → symbol
        self.tip = me.top_m[2] - grasp_depth(me)

    def _without(self, *gone: str) -> tuple[bool, list[Obstacle]]:
        ids = (*self.up, *(p.scene_id for p in self.poses if self.movers.get(p.scene_id) in gone))
        grasp, hits = find_grasp(self.me, self.poses, self.tip, exclude=ids)
        return grasp is not None, hits

    def _blockers(self, hits: list[Obstacle], skip: str = "") -> list[str]:
        # a neighbour the domain can pick (on the table or in a tray, nothing on it), not a tray wall
        return sorted({self.movers[h.owner] for h in hits if h.owner in self.movers and h.part == ""} - {skip})

    def atoms(self, sym: str) -> list[Atom]:
        ok, hits = self._without()
        if ok or not hits:
            return []  # clear, or too wide for the stroke (graspable says so already)
        singles: list[str] = []
        second: dict[str, list[str]] = {}
        for n in self._blockers(hits):
            freed, more = self._without(n)
            if freed:
                singles.append(n)
            else:  # what the fingers still touch with n gone names the other one
                second[n] = self._blockers(more, skip=n)
        out = [Atom(predicate=HEMMED, args=(sym,))]
        out += [Atom(predicate=FREES, args=(n, sym)) for n in singles]
        if not singles:
            pairs = sorted({(min(n, m), max(n, m)) for n, ms in second.items() for m in ms if self._without(n, m)[0]})
            for a, b in pairs:
                out += [Atom(predicate=OPENS, args=(a, b, sym)), Atom(predicate=OPENS, args=(b, a, sym))]
        return out


def with_access(state: SymbolicState, poses: Mapping[str, ObjectPose]) -> SymbolicState:
    """``state`` with its ``hemmed``/``frees`` atoms computed from ``poses`` (by symbol; the poses
    execution's belief starts from, so that planning and the pick-time search agree)."""
    if state.frame != "base":
        return state
    movable = {o.symbol for o in state.objects if o.graspable}
    clear = {a.args[0] for a in state.atoms if a.predicate == "clear"}
    on_pairs = [(a.args[0], a.args[1]) for a in state.atoms if a.predicate == "on"]
    kept = tuple(a for a in state.derived if a.predicate not in (HEMMED, FREES, OPENS))
    return state.model_copy(update={"derived": kept + tuple(access_atoms(poses, movable, clear, on_pairs))})


def movable(state: SymbolicState, symbol: str) -> bool:
    """Graspable, and not hemmed in where moving no one or two neighbours frees it."""
    d = state.derived
    stuck = Atom(predicate=HEMMED, args=(symbol,)) in d and not any(
        (a.predicate == FREES and a.args[1] == symbol) or (a.predicate == OPENS and a.args[2] == symbol) for a in d)
    return state.object(symbol).graspable and not stuck


def why_not_movable(state: SymbolicState, symbol: str) -> str:
    """Why a goal may not move ``symbol``, in words (the derived facts that say so)."""
    d = set(state.derived)
    why = []
    if Atom(predicate=HEMMED, args=(symbol,)) in d:
        why.append("hemmed in: no clear grasp between its neighbours or its tray's walls")
    if Atom(predicate="fits_gripper", args=(symbol,)) not in d:
        why.append("too wide for the 2F-85")
    if Atom(predicate="depth_confident", args=(symbol,)) not in d:
        why.append("its depth is uncertain")
    if not any(a.predicate == "reachable" and a.args[0] == symbol for a in d):
        why.append("out of reach")
    return ", ".join(why) or "see plantorv explain"
