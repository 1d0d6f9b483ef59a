"""Choosing a grasp yaw and a place spot that leave room for the object and the open 2F-85 fingers.

Both searches are deterministic (fixed candidate order, first clear one wins) and raise
:class:`ExecutionError` naming what is in the way when nothing is clear, so an action fails before
the arm moves. Candidates: a grasp tries the object's own yaw, then (for a near-square footprint)
the other pair of faces; a place tries the yaw squared with its support, then a quarter turn, over
spots ordered per target kind (tray: equal cells along its long axis first, then a fine grid from one
end, so a second object still fits beside the first; region: outwards from the centre; table: nearest to where the object was).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from plantorv.errors import ExecutionError
from plantorv.execution.clearance import (
    Obstacle,
    obstacles,
    pose_footprint,
)
from plantorv.execution.robot import GRIPPER_MAX_WIDTH_M
from plantorv.execution.targets import Belief, ObjectPose
from plantorv.geometry.footprint import Footprint
from plantorv.geometry.grasping import (  # noqa: F401
    PAD_EDGE_MARGIN_M,
    Grasp,
    find_grasp,
    grasp_depth,
    grasp_shifts,
    hit_names,
)
from plantorv.geometry.placing import (  # noqa: F401  (the tray search is shared with knowledge's room(T))
    FINGER_THICKNESS_M,
    GRIP_CLEARANCE_M,
    MIN_GRIP_MARGIN_M,
    SECOND_SUPPORT_M,
    SLOT_GAP_M,
    SPOT_STEP_M,
    Held,
    Tray,
    along_tool_x,
    openings,
    place_at,
    tray_search,
)

REGION_EDGE_MARGIN_M = 0.01  # keep the centre this far inside a region's disc (re-perception error)
LOOKAHEAD_M = 0.15  # obstacles farther than this beyond a search area are ignored


@dataclass(frozen=True, slots=True)
class Spot:
    x: float
    y: float
    tool_yaw: float
    object_yaw: float
    opening_m: float


def choose_grasp(belief: Belief, symbol: str, tip_z: float) -> Grasp:
    """The first yaw, position along the faces and opening whose fingers clear every neighbour and tray
    wall at ``tip_z``: centred grasps at either yaw first, then ones slid along the faces."""
    me = belief.pose_of(symbol)
    grasp, hits = find_grasp(me, belief.poses.values(), tip_z)
    if grasp is not None:
        return grasp
    if not hits:
        raise ExecutionError(
            f"object {symbol} ({me.scene_id}) is {me.width_m * 1000:.0f} mm across; the 2F-85 opens to {GRIPPER_MAX_WIDTH_M * 1000:.0f} mm"
        )
    raise ExecutionError(
        f"no clear grasp for {symbol!r}: the open fingers would touch {hit_names(hits, belief.names)} at every gripper yaw "
        "and position along the faces; move the neighbour first or re-plan"
    )


class _Search:
    """One place search: the held object, its support height, and what is around."""

    def __init__(self, belief: Belief, symbol: str, bottom_z: float, grasp_depth_m: float, center: tuple[float, float], extent_m: float,
                 exclude: tuple[str, ...] = (), on_block: bool = False) -> None:
        self.me = belief.pose_of(symbol)
        self.offset = belief.grasp_offsets.get(self.me.scene_id, 0.0)
        self.shift = belief.grasp_shifts.get(self.me.scene_id, 0.0)
        quarter = round(self.offset / (math.pi / 2)) % 2 == 1
        self.across = self.me.length_m if quarter else self.me.width_m
        self.bottom_z = bottom_z
        self.tip_z = bottom_z + self.me.height_m - grasp_depth_m
        self.obs = obstacles(belief.poses.values(), {self.me.scene_id, *exclude}, center, extent_m + LOOKAHEAD_M)
        self.hits: list[Obstacle] = []
        self.flush = SECOND_SUPPORT_M if on_block else -1e-3  # the support itself is excluded then

    def held(self) -> Held:
        me = self.me
        return Held(me.length_m, me.width_m, me.kind == "cylinder", self.across, self.offset, self.bottom_z, self.tip_z,
                    self.shift, self.flush)

    def try_spot(self, x: float, y: float, base_yaw: float) -> Spot | None:
        p = place_at(self.held(), x, y, base_yaw, self.obs, self.hits)
        return None if p is None else Spot(p.x, p.y, p.tool_yaw, p.object_yaw, p.opening_m)

    def first(self, spots: Iterator[tuple[float, float]], base_yaw: float) -> Spot | None:
        for x, y in spots:
            spot = self.try_spot(x, y, base_yaw)
            if spot is not None:
                return spot
        return None


AVOID_M = 0.01  # a spot this close to one the arm does not reach is skipped too
STACK_SLACK_M = 0.005  # how far off its support's centre a stacked block may go, and a tower's room is kept for


def _slack(reach: float) -> list[tuple[float, float]]:
    """(0, 0), then the eight offsets of length ``reach`` around it."""
    return [(0.0, 0.0)] + [(reach * math.cos(k * math.pi / 4), reach * math.sin(k * math.pi / 4)) for k in range(8)]


def _squared(tool_yaw: float, base: float) -> float:
    """``base`` plus the quarter turns nearest to ``tool_yaw``."""
    return base + round((tool_yaw - base) / (math.pi / 2)) * (math.pi / 2)


def tray_spot(belief: Belief, symbol: str, tray_symbol: str, bottom_z: float, grasp_depth_m: float, tool_yaw: float,
              avoid: Sequence[tuple[float, float]] = ()) -> Spot:
    """Execution's tray search for ``symbol`` in ``tray_symbol``, skipping spots within a centimetre of
    ``avoid`` (spots the arm was found not to reach)."""
    tray = belief.pose_of(tray_symbol)
    search = _Search(belief, symbol, bottom_z, grasp_depth_m, tray.xy, tray.length_m / 2.0)
    # The only object the plan puts here goes to the middle; otherwise cells along the long axis, then
    # a fine grid (plantorv.geometry.placing.tray_candidates), so the tray keeps room for the next one.
    found = tray_search(Tray(tray.xy[0], tray.xy[1], tray.length_m, tray.width_m, tray.yaw_rad), search.held(), search.obs,
                        _squared(tool_yaw, tray.yaw_rad), centre_first=belief.tray_arrivals.get(tray_symbol, 2) <= 1,
                        hits=search.hits, accept=lambda p: all(math.hypot(p.x - x, p.y - y) > AVOID_M for x, y in avoid))
    spot = None if found is None else Spot(found.x, found.y, found.tool_yaw, found.object_yaw, found.opening_m)
    if spot is None:
        t = pose_footprint(tray)
        inside = [sid for sid, p in belief.poses.items() if sid not in (tray.scene_id, search.me.scene_id) and t.contains_point(*p.xy)]
        what = f"occupied by {', '.join(inside)}" if inside else f"empty, but {symbol} and the open fingers do not fit in it"
        raise ExecutionError(f"tray {tray_symbol} has no free spot for {symbol} ({what})")
    return spot


def region_spot(belief: Belief, symbol: str, region: str, bottom_z: float, grasp_depth_m: float, tool_yaw: float) -> Spot:
    (cx, cy), radius = belief.region(region)
    reach = max(radius - min(REGION_EDGE_MARGIN_M, radius / 2.0), 0.0)
    search = _Search(belief, symbol, bottom_z, grasp_depth_m, (cx, cy), reach)

    def spots() -> Iterator[tuple[float, float]]:
        yield cx, cy
        for k in range(1, int(reach / SPOT_STEP_M) + 1):
            r = k * SPOT_STEP_M
            n = max(8, math.ceil(2 * math.pi * r / SPOT_STEP_M))
            for i in range(n):
                a = 2 * math.pi * i / n
                yield cx + r * math.cos(a), cy + r * math.sin(a)

    spot = search.first(spots(), tool_yaw)
    if spot is None:
        raise ExecutionError(
            f"region {region!r} has no free spot for {symbol!r} within {radius * 1000:.0f} mm of its centre "
            f"({cx:.3f}, {cy:.3f}): {hit_names(search.hits, belief.names) or 'the object does not fit'} in the way"
        )
    return spot


def table_spot(belief: Belief, symbol: str, reach: tuple[float, float], bottom_z: float, grasp_depth_m: float, tool_yaw: float,
               comfort_m: float | None = None) -> Spot:
    """A table spot within the reach band, nearest to where the object was; spots within ``comfort_m`` of
    the base first (an object put aside may later go onto a tower, which the arm reaches high only nearer
    its base). A spot for a tower's base also leaves room for what the plan stacks on it, with the open
    fingers around it."""
    me = belief.pose_of(symbol)
    r_me = max(me.length_m, me.width_m) / 2.0
    cands: list[tuple[bool, float, float, float]] = []
    for r in np.arange(reach[0] + r_me, reach[1] - r_me + 1e-9, 0.01):
        far = comfort_m is not None and float(r) > comfort_m
        for a in np.linspace(-math.pi / 2, math.pi / 2, max(9, int(math.pi * r / 0.01))):
            x, y = float(r * math.cos(a)), float(r * math.sin(a))
            cands.append((far, math.hypot(x - me.xy[0], y - me.xy[1]), x, y))
    cands.sort()
    search = _Search(belief, symbol, bottom_z, grasp_depth_m, (0.0, 0.0), reach[1])
    search.obs.extend(_towers_to_come(belief, symbol))
    rest = [p for p in belief.poses.values() if p.scene_id != me.scene_id]
    clear_now: dict[str, tuple[str, ...] | None] = {}  # neighbour → what hems it with ``me`` lifted (the same for every spot)
    above = [_Search(belief, u, bottom_z + lift, grasp_depth(belief.pose_of(u)), (0.0, 0.0), reach[1], exclude=(me.scene_id, *under),
                     on_block=True)
             for u, lift, under in _tower_above(belief, symbol, me.height_m)]
    for _, _, x, y in cands:
        spot = search.try_spot(x, y, tool_yaw)
        if spot is not None and not _hems(me, spot, bottom_z, rest, clear_now) \
                and all(s.try_spot(x + dx, y + dy, spot.object_yaw) is not None for s in above for dx, dy in _slack(STACK_SLACK_M)):
            return spot
    raise ExecutionError(f"no free table spot within reach to put {symbol!r} down")


def _tower_above(belief: Belief, symbol: str, height_m: float) -> list[tuple[str, float, tuple[str, ...]]]:
    """Every block the plan stacks on ``symbol`` or on what goes onto it, with the height of its bottom
    above ``symbol``'s bottom and the scene ids below it: a wider block two levels up needs room too."""
    out: list[tuple[str, float, tuple[str, ...]]] = []
    todo: list[tuple[str, float, tuple[str, ...]]] = [(symbol, height_m, ())]
    while todo:
        low, lift, under = todo.pop()
        for u in belief.stack_arrivals.get(low, ()):
            if belief.scene_id(u) not in belief.poses or any(u == seen for seen, _, _ in out) or u == symbol:
                continue
            p = belief.pose_of(u)
            out.append((u, lift, under))
            todo.append((u, lift + p.height_m, (*under, p.scene_id)))
    return out


def _towers_to_come(belief: Belief, symbol: str) -> list[Obstacle]:
    """The room every other tower of the plan will take, as if built: each block stacked there, squared
    out by the open fingers around it at either yaw. An object put aside must not crowd a tower still to
    come (it would stand where a wider block two levels up, or the fingers placing it, have to go)."""
    out: list[Obstacle] = []
    for base in belief.stack_arrivals:
        if base == symbol or belief.scene_id(base) not in belief.poses:
            continue
        b = belief.pose_of(base)
        for u, lift, _ in _tower_above(belief, base, b.height_m):
            if u == symbol:
                continue
            p = belief.pose_of(u)
            half = max(p.length_m, p.width_m) / 2.0 + FINGER_THICKNESS_M + GRIP_CLEARANCE_M / 2.0
            out.append(Obstacle(p.scene_id, Footprint(b.xy[0], b.xy[1], half, half, b.yaw_rad, False), b.bottom_z + lift + p.height_m))
    return out


def _hems(me: ObjectPose, spot: Spot, bottom_z: float, rest: list[ObjectPose], clear_now: dict[str, tuple[str, ...] | None]
          ) -> bool:
    """Would ``me`` put down at ``spot`` take away the last clear grasp of a neighbour in ``rest``, now or
    once the other neighbours hemming it in have moved? (An object moved aside to free another must not be
    put back where it hemmed it in.) ``clear_now`` caches, per neighbour without ``me``, ``()`` when it has
    a clear grasp, else the neighbours its fingers touch (``None``: nothing frees it)."""
    moved = me.moved_to(spot.x, spot.y, bottom_z, spot.object_yaw)
    for q in rest:
        if q.kind == "tray" or math.hypot(q.xy[0] - spot.x, q.xy[1] - spot.y) > 0.15:
            continue
        tip = q.top_m[2] - grasp_depth(q)
        if q.scene_id not in clear_now:
            clear_now[q.scene_id] = _blockers_of(q, rest, tip)
        others = clear_now[q.scene_id]
        if others is not None and find_grasp(q, [*rest, moved], tip, exclude=others)[0] is None:
            return True
    return False


def _blockers_of(q: ObjectPose, rest: list[ObjectPose], tip: float) -> tuple[str, ...] | None:
    """``()`` when ``q`` has a clear grasp among ``rest``; else the objects its fingers touch, when moving
    them all clears it (a pair moved aside one at a time); else ``None``."""
    grasp, hits = find_grasp(q, rest, tip)
    if grasp is not None:
        return ()
    touched = tuple(sorted({h.owner for h in hits if h.part == ""}))
    return touched if touched and find_grasp(q, rest, tip, exclude=touched)[0] is not None else None


def block_spot(belief: Belief, symbol: str, lower_symbol: str, bottom_z: float, grasp_depth_m: float, tool_yaw: float) -> Spot:
    lower: ObjectPose = belief.pose_of(lower_symbol)
    search = _Search(belief, symbol, bottom_z, grasp_depth_m, lower.xy, 0.0, exclude=(lower.scene_id,), on_block=True)
    base_yaw = _squared(tool_yaw, lower.yaw_rad)
    # Centred first; then a few millimetres off centre (the centre stays well on the top face), which
    # frees fingers that just touch a neighbour.
    reach = min(STACK_SLACK_M, 0.25 * min(lower.length_m, lower.width_m))
    spot = search.first(((lower.xy[0] + dx, lower.xy[1] + dy) for dx, dy in _slack(reach)), base_yaw)
    if spot is None:
        raise ExecutionError(
            f"cannot place {symbol!r} on top of {lower_symbol}: {hit_names(search.hits, belief.names)} would be touched by it or the opening fingers"
        )
    return spot
