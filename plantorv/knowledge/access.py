"""Access: can the open 2F-85 reach an object between its neighbours, and which neighbour would free it?

The same grasp search execution runs at pick time (:func:`plantorv.geometry.grasping.find_grasp`:
every yaw, every slide along the faces, every opening) on the scene's outlines. An object on the table
(on the table, in a tray or on another object) whose every grasp the open fingers would touch a
neighbour or a tray wall with is ``hemmed``; a neighbour on the table that the robot can move, with
nothing on it, whose removal leaves a clear grasp ``frees`` it.
Planning then moves that neighbour first (the domains' ``grip_free`` fluent) instead of finding out at
execution. Objects in a tray hemmed by its walls, or by two neighbours at once, stay hemmed: no single
move frees them, and planning says so up front.

Scenes in the camera frame (no ``T_base_camera``) are not checked: outlines need the table plane.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from plantorv.geometry.grasping import ObjectPose, find_grasp
from plantorv.geometry.placing import FINGER_DEPTH_M, TRAY_WALL_M
from plantorv.knowledge.state import Atom
from plantorv.model.scene import SceneObject

HEMMED = "hemmed"  # derived: every grasp of the object is blocked by its neighbours
FREES = "frees"  # derived: frees(N, O): with N moved away, O has a clear grasp


def pose(o: SceneObject, kind: str) -> ObjectPose | None:
    """An object's outline and top as execution's belief starts it (base frame), or None without one."""
    if o.position_base_m is None or o.size_m is None:
        return None
    x, y, zc = (float(v) for v in o.position_base_m)
    sx, sy, sz = (float(v) for v in o.size_m)
    if o.footprint_m is not None and o.footprint_yaw_rad is not None:
        length, width, yaw = float(max(o.footprint_m)), float(min(o.footprint_m)), float(o.footprint_yaw_rad)
    else:  # the axis-aligned box contains the object however it is turned
        length, width, yaw = max(sx, sy), min(sx, sy), (0.0 if sx >= sy else math.pi / 2)
    if width > length:
        length, width, yaw = width, length, yaw + math.pi / 2
    top = zc - sz / 2.0 + (TRAY_WALL_M if kind == "tray" else sz)
    return ObjectPose(o.id, kind, (x, y, top), yaw, width, length, sz)


def access_atoms(objects: Iterable[tuple[str, SceneObject, str]], movable: set[str], on_table: set[str],
                 clear: set[str], on_pairs: Iterable[tuple[str, str]] = ()) -> list[Atom]:
    """``hemmed(O)`` and ``frees(N, O)`` for the scene's (symbol, object, kind) triples: ``movable`` are the
    graspable symbols, ``on_table``/``clear`` those standing on the table and with nothing on them,
    ``on_pairs`` the (upper, lower) stacks: what stands on an object leaves before it is grasped."""
    above: dict[str, set[str]] = {}
    pairs = list(on_pairs)
    changed = True
    while changed:  # everything above each object, however high the stack
        changed = False
        for x, y in pairs:
            add = {x} | above.get(x, set())
            if not add <= above.setdefault(y, set()):
                above[y] |= add
                changed = True
    poses: dict[str, ObjectPose] = {}
    for sym, o, kind in objects:
        p = pose(o, kind)
        if p is not None:
            poses[sym] = p
    by_id = {p.scene_id: s for s, p in poses.items()}
    out: list[Atom] = []
    for sym in sorted(movable & set(poses)):
        me = poses[sym]
        tip = me.top_m[2] - (min(FINGER_DEPTH_M, me.height_m / 2.0) if me.height_m > 0 else 0.0)
        up = tuple(poses[u].scene_id for u in above.get(sym, set()) if u in poses)
        grasp, hits = find_grasp(me, poses.values(), tip, exclude=up)
        if grasp is not None or not hits:
            continue  # clear, or too wide for the stroke (graspable says so already)
        out.append(Atom(predicate=HEMMED, args=(sym,)))
        blockers = sorted({by_id[h.owner] for h in hits if h.owner in by_id and h.part == ""})
        for n in blockers:
            if n in movable and n in on_table and n in clear:
                freed, _ = find_grasp(me, poses.values(), tip, exclude=(*up, poses[n].scene_id))
                if freed is not None:
                    out.append(Atom(predicate=FREES, args=(n, sym)))
    return out
