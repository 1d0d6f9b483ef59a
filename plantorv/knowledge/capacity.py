"""Capacity: how many of the objects a goal sends into a tray its floor holds, fingers included.

``room(T)`` says one more object fits; a goal may send several. Before any plan is made, the objects
bound for each tray are put down one after another by execution's own tray search
(:func:`plantorv.geometry.placing.tray_search`: the same candidate cells, clearances and tool yaws),
largest first, among the tray's walls, what stays in it and every neighbour near its rim. What does not
fit is refused up front, naming the tray and how many it holds ("the blue tray holds 3 of these 4
objects"), instead of failing at the last place with "no free spot". An object with another on it is
partly out of sight (its measured footprint is at least the upper one's): it is taken to fit, and
checked again once a photo shows it uncovered.

What stays: every object in the tray that the goal does not send elsewhere. When what enters does not fit
beside what stays, the graspable objects the goal names nowhere leave, largest first and as few as make
room: :func:`check_capacity` returns their ``on_table`` atoms for the goal (the caller adds them and says
so) rather than refusing — the plan is told which, instead of juggling any resident out and back in. A
tray that takes all that enters beside everything in it now, whichever grasp carries each object, has
room for the plan (:func:`make_room` adds ``room(T)``: the state's room is judged for the scene's
largest objects). Trays whose turn is unknown (no base-frame outline) are not checked here; ``room(T)``
and execution still are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from plantorv.errors import GoalError
from plantorv.geometry import placing
from plantorv.geometry.footprint import Footprint
from plantorv.knowledge import spots
from plantorv.logs import get_logger
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import Atom, Derivation, Goal, ObjectSymbol, SymbolicState

log = get_logger("knowledge")

NEAR_M = 0.06  # neighbours this close to a tray's outline can touch the fingers over its rim


def _footprint(o: SceneObject) -> tuple[float, float] | None:
    if o.footprint_m is not None:
        return max(o.footprint_m), min(o.footprint_m)
    if o.size_m is not None:
        return max(o.size_m[:2]), min(o.size_m[:2])
    return None


def _area(o: SceneObject) -> float:
    fp = _footprint(o)
    return fp[0] * fp[1] if fp is not None else 0.0


def fits(tray: SceneObject, entering: Sequence[SceneObject], obstacles: Sequence[tuple[SceneObject, str]],
         every_grip: bool = False) -> list[SceneObject] | None:
    """The entering objects the tray's floor takes, put down largest first (None: the tray's outline is
    unknown). ``obstacles``: what stays in or near the tray, with each one's kind. An object is taken when
    a spot is found for one of the grasps execution may take (:func:`spots.grips`), or with ``every_grip``
    for each of them (execution chooses the grasp at the pick, before it looks for the spot)."""
    if tray.position_base_m is None or tray.footprint_m is None or tray.footprint_yaw_rad is None or tray.size_m is None:
        return None
    (x, y, z), h = tray.position_base_m, tray.size_m[2]
    t = placing.Tray(x, y, max(tray.footprint_m), min(tray.footprint_m), tray.footprint_yaw_rad)
    floor_z = z - h / 2.0 + placing.TRAY_WALL_M
    obs: list[placing.Box] = list(spots.tray_obstacles(t, floor_z, z + h / 2.0))
    obs += [b for other, kind in obstacles if (b := spots.object_solid(other, kind)) is not None]
    taken: list[SceneObject] = []
    for e in sorted(entering, key=lambda o: -_area(o)):
        fp = _footprint(e)
        if fp is None:
            taken.append(e)  # no outline to pack: leave it to execution
            continue
        height = float(e.size_m[2]) if e.size_m is not None else None
        found = [spots.tray_spot(t, floor_z, obs, fp, height, grip) for grip in spots.grips(fp)]
        placed = next((p for p in found if p is not None), None)
        if placed is None or every_grip and None in found:
            continue
        taken.append(e)
        body = Footprint(placed.x, placed.y, fp[0] / 2.0, fp[1] / 2.0, placed.object_yaw, False)
        obs.append(placing.Box(body, floor_z + placing.TRAY_DROP_M + (height or 0.0)))
    return taken


def check_capacity(scene: Scene, state: SymbolicState, goal: Sequence[Atom]) -> list[Atom]:
    """Raise a one-line :class:`GoalError` when a tray cannot hold what the goal sends into it; return the
    ``on_table`` atoms of the objects that must first leave a tray to make room (see the module text)."""
    return _judge(scene, state, goal)[0]


def _judge(scene: Scene, state: SymbolicState, goal: Sequence[Atom]) -> tuple[list[Atom], set[str]]:
    """:func:`check_capacity`'s atoms, and the trays whose floor was seen to take all that enters it beside
    everything in it now, with nothing set aside."""
    by_sym = {o.symbol: o for o in state.objects}
    by_id = {so.id: so for so in scene.objects}
    scene_of = {o.symbol: by_id[o.scene_id] for o in state.objects if o.scene_id in by_id}
    have = set(state.atoms)
    bound: dict[str, list[str]] = {}
    for a in goal:
        if a.predicate == "in" and a not in have and a.args[0] in scene_of and a.args[1] in scene_of:
            bound.setdefault(a.args[1], []).append(a.args[0])
    placed_by_goal = {a.args[0] for a in goal if a.predicate in ("in", "on", "on_table", "at_region")}
    aside: list[Atom] = []
    roomy: set[str] = set()
    # An object that carries another is partly out of sight: its footprint is the one above it at least,
    # and may be far smaller. It is taken to fit until it is seen (the loop re-checks after each photo).
    carrying = {a.args[1] for a in state.atoms if a.predicate == "on"}
    for tray_sym, entering in sorted(bound.items()):
        tray = scene_of[tray_sym]
        hidden = {s for s in entering if s in carrying}
        inside = [a.args[0] for a in state.atoms if a.predicate == "in" and a.args[1] == tray_sym]
        # Everything in it that the goal does not send elsewhere stays ...
        staying = [s for s in inside if s not in entering
                   and (Atom(predicate="in", args=(s, tray_sym)) in goal or s not in placed_by_goal)]
        # Of those, the graspable ones the goal names nowhere may leave too, largest first, as few as make room.
        movable = sorted((s for s in staying if s in scene_of and s not in placed_by_goal and by_sym[s].graspable
                          and Atom(predicate="in", args=(s, tray_sym)) not in goal), key=lambda s: -_area(scene_of[s]))
        room = _Room(scene, tray, by_sym, scene_of, entering, inside, staying, movable)
        left_out, kept, got = room.packed(entering)
        if got is not None and len(got) < len(entering) and hidden:
            # Room is made for the carriers as measured; only when that fails are they taken to fit.
            seen = [s for s in entering if s not in hidden]
            left2, _, got2 = room.packed(seen)
            if got2 is not None and len(got2) >= len(seen):
                left_out, got = left2, [*got2, *(scene_of[s] for s in hidden)]
        if got is None or len(got) >= len(entering):
            aside += [Atom(predicate="on_table", args=(s,)) for s in left_out]
            if got is not None and not left_out and not hidden and room.surely_fits(entering):
                roomy.add(tray_sym)
            continue
        left = sorted(s for s in entering if scene_of[s] not in got)
        raise GoalError(
            f"the {by_sym[tray_sym].tag or tray_sym} holds {len(got)} of these {len(entering)} objects "
            f"({', '.join(sorted(entering))}) with room for the gripper's fingers"
            f"{' beside what stays in it (' + ', '.join(sorted(kept)) + ')' if kept else ''}; {', '.join(left)} would not fit — "
            "name another tray for them, or clear it first"
        )
    return aside, roomy


@dataclass(frozen=True)
class _Room:
    """One tray's packing problem: what enters, what is in it, what stays, what may leave."""

    scene: Scene
    tray: SceneObject
    by_sym: dict[str, ObjectSymbol]
    scene_of: dict[str, SceneObject]
    entering: list[str]
    inside: list[str]
    staying: list[str]
    movable: list[str]

    def packed(self, measured: list[str]) -> tuple[list[str], list[str], list[SceneObject] | None]:
        """(set aside, kept, what of ``measured`` the floor takes): as few set aside as make room."""
        left_out: list[str] = []
        while True:
            kept = [s for s in self.staying if s not in left_out]
            obstacles = self._obstacles(kept, [s for s in self.inside if s not in kept])
            got = fits(self.tray, [self.scene_of[s] for s in measured], obstacles)
            if got is None or len(got) >= len(measured) or len(left_out) == len(self.movable):
                return left_out, kept, got
            left_out.append(self.movable[len(left_out)])

    def surely_fits(self, entering: list[str]) -> bool:
        """Whether the floor takes all of ``entering`` beside everything in the tray now (the plan may put
        them in before a resident that the goal sends elsewhere leaves), whichever grasp carries each."""
        obstacles = self._obstacles([s for s in self.inside if s not in entering], self.inside)
        got = fits(self.tray, [self.scene_of[s] for s in entering], obstacles, every_grip=True)
        return got is not None and len(got) >= len(entering)

    def _obstacles(self, there: list[str], unseen: list[str]) -> list[tuple[SceneObject, str]]:
        """``there`` (in the tray) and the neighbours near its rim, leaving out what enters and ``unseen``."""
        near = _near(self.scene, self.tray, {self.scene_of[s].id for s in (*self.entering, *unseen)} | {self.tray.id})
        return [(self.scene_of[s], self.by_sym[s].type) for s in there if s in self.scene_of] + near


def _near(scene: Scene, tray: SceneObject, skip: set[str]) -> list[tuple[SceneObject, str]]:
    """Objects outside the tray whose outline comes within :data:`NEAR_M` of its box (fingers reach over
    the rim), other trays by their walls' box."""
    if tray.position_base_m is None or tray.size_m is None:
        return []
    (x, y, _), (sx, sy, _) = tray.position_base_m, tray.size_m
    out: list[tuple[SceneObject, str]] = []
    for o in scene.objects:
        if o.id in skip or o.position_base_m is None or o.size_m is None:
            continue
        (ox, oy, _), (osx, osy, _) = o.position_base_m, o.size_m
        if abs(ox - x) < (sx + osx) / 2.0 + NEAR_M and abs(oy - y) < (sy + osy) / 2.0 + NEAR_M:
            shape = (o.attributes.shape or "").lower()
            if shape != "tray":
                out.append((o, "cylinder" if shape == "cylinder" else "box"))
    return out


def make_room(scene: Scene, state: SymbolicState, goal: Goal) -> tuple[SymbolicState, Goal]:
    """The state and goal to plan with: refused when a tray cannot hold what enters it, else with the
    set-aside atoms of :func:`check_capacity` in the goal (a note names each object that leaves a tray to
    make room) and those trays without ``room(T)`` in the state — one free spot is not room for all that
    enters, so the plan takes the set-aside objects out before it puts anything in."""
    judged, roomy = _judge(scene, state, goal.atoms)
    aside = [a for a in judged if a not in goal.atoms]
    # room(T) is judged for the scene's largest objects; a tray that takes what this goal sends into it
    # (all it accepts) beside everything in it now has room for the plan, or the engine juggles residents out
    # and back in to "make" room, and the ones it puts back find the spots taken.
    opened = [Atom(predicate="room", args=(t,)) for t in sorted(roomy) if Atom(predicate="room", args=(t,)) not in state.atoms]
    if opened:
        log.info("room measured for what enters: %s", ", ".join(a.args[0] for a in opened))
        state = state.model_copy(update={"atoms": (*state.atoms, *opened)})
    if not aside:
        return state, goal
    where = {a.args[0]: a.args[1] for a in state.atoms if a.predicate == "in"}
    notes = tuple(f"{a.args[0]} leaves the {where.get(a.args[0], 'tray')} to make room" for a in aside)
    log.info("set aside to make room: %s", ", ".join(a.args[0] for a in aside))
    why = tuple(Derivation(atom=a, rule="capacity: set aside to make room",
                           support=tuple(b for b in state.atoms if b.predicate == "in" and b.args[0] == a.args[0]))
                for a in aside)
    full = {Atom(predicate="room", args=(where[a.args[0]],)) for a in aside if a.args[0] in where}
    state = state.model_copy(update={"atoms": tuple(a for a in state.atoms if a not in full)})
    return state, goal.model_copy(update={"atoms": (*goal.atoms, *aside), "notes": (*goal.notes, *notes),
                                          "derivations": (*goal.derivations, *why) if goal.derivations else ()})
