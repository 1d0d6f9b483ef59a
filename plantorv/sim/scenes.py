"""Built-in demo scenes, the seeded random scene generator, and the ``sim:...`` source resolver.

Source strings (what perception writes into ``Scene.provenance.source`` for synthetic frames)::

    sim:demo:<name>             a built-in demo scene (see :data:`DEMOS`)
    sim:random:<seed>[:<n>]     random scene number n (default 1) of the generator seeded with <seed>
    sim:file:<path>             a world JSON file, or a ground-truth JSON file (it embeds its world)
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from plantorv.errors import SimError
from plantorv.geometry.footprint import Footprint
from plantorv.sim.markers import BASE_MARKER_XY, WORLD_MARKER_XY
from plantorv.sim.objects import PALETTE, Kind, SimObject
from plantorv.sim.world import World

DEFAULT_DEMO = "trays"
TRAY_SIZE = (0.16, 0.12, 0.04)
# The sorting demo's trays hold a 10 cm charger and a power adapter side by side (as the paper's do),
# which a 16x12 cm tray cannot with room for the gripper's fingers.
LARGE_TRAY_SIZE = (0.20, 0.15, 0.04)


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def make_object(world: World, name: str, kind: Kind, color: str, size: tuple[float, float, float],
                oid: str | None = None) -> SimObject:
    """A new object value with a unique id derived from its name (not yet in the world)."""
    base = oid or _slug(name)
    oid, n = base, 1
    while oid in world:
        n += 1
        oid = f"{base}_{n}"
    return SimObject(id=oid, name=name, kind=kind, color=color, rgb=PALETTE[color], size_m=size)


def _put(world: World, name: str, kind: Kind, color: str, size: tuple[float, float, float],
         x: float, y: float, yaw_deg: float = 0.0) -> SimObject:
    return world.add(make_object(world, name, kind, color, size), x, y, math.radians(yaw_deg))


# -- demo scenes ------------------------------------------------------------------------------------
def demo_trays() -> World:
    """Default scene: three trays; red, green and two blue blocks, one blue block already in the red tray."""
    w = World(name="trays", labels=["Red tray", "Blue tray", "Green tray", "Red block", "Green block", "Blue block"])
    _put(w, "Red tray", "tray", "red", TRAY_SIZE, 0.31, 0.21, 8)
    _put(w, "Blue tray", "tray", "blue", TRAY_SIZE, 0.38, 0.0, 0)
    _put(w, "Green tray", "tray", "green", TRAY_SIZE, 0.30, -0.21, -8)
    _put(w, "Red block", "block", "red", (0.04, 0.04, 0.04), 0.20, 0.06, 15)
    _put(w, "Green block", "block", "green", (0.045, 0.045, 0.04), 0.21, -0.08, -20)
    _put(w, "Blue block", "block", "blue", (0.04, 0.04, 0.04), 0.25, 0.0, 30)
    _put(w, "Blue block", "block", "blue", (0.04, 0.04, 0.04), 0.32, 0.21, 5)
    return w


def demo_sort_trays() -> World:
    """The paper's sorting demo: a blue tray with an orange box in it, a red tray, three items to sort."""
    w = World(name="sort-trays", labels=["Blue tray", "Red tray", "Orange small box", "Measuring tape", "Black charger", "Black power adapter"])
    _put(w, "Blue tray", "tray", "blue", LARGE_TRAY_SIZE, 0.34, 0.18, 5)
    _put(w, "Red tray", "tray", "red", LARGE_TRAY_SIZE, 0.34, -0.18, -5)
    _put(w, "Orange small box", "box", "orange", (0.05, 0.035, 0.035), 0.345, 0.17, 20)
    _put(w, "Measuring tape", "cylinder", "yellow", (0.065, 0.065, 0.035), 0.21, 0.09, 0)
    _put(w, "Black charger", "box", "black", (0.10, 0.055, 0.03), 0.22, -0.06, 70)
    _put(w, "Black power adapter", "box", "black", (0.045, 0.045, 0.04), 0.40, 0.0, 10)
    return w


def demo_tower() -> World:
    """The paper's tower demo: yellow and orange blocks in the red tray, a red block between the trays."""
    w = World(name="tower", labels=["Red tray", "Blue tray", "Yellow block", "Orange block", "Red block"])
    _put(w, "Red tray", "tray", "red", TRAY_SIZE, 0.32, 0.18, 0)
    _put(w, "Blue tray", "tray", "blue", TRAY_SIZE, 0.32, -0.18, 0)
    _put(w, "Yellow block", "block", "yellow", (0.045, 0.045, 0.045), 0.285, 0.18, 10)
    _put(w, "Orange block", "block", "orange", (0.045, 0.045, 0.045), 0.355, 0.18, -12)
    _put(w, "Red block", "block", "red", (0.045, 0.045, 0.045), 0.33, 0.0, 25)
    return w


def demo_colors() -> World:
    """The paper's colour demo: two blue and two red blocks scattered, a blue and a red tray."""
    w = World(name="colors", labels=["Blue block", "Red block", "Blue tray", "Red tray"])
    _put(w, "Blue tray", "tray", "blue", TRAY_SIZE, 0.36, 0.19, -6)
    _put(w, "Red tray", "tray", "red", TRAY_SIZE, 0.36, -0.19, 6)
    _put(w, "Blue block", "block", "blue", (0.04, 0.04, 0.04), 0.19, 0.12, 20)
    _put(w, "Red block", "block", "red", (0.04, 0.04, 0.04), 0.22, -0.02, -15)
    _put(w, "Blue block", "block", "blue", (0.04, 0.04, 0.04), 0.40, 0.02, 40)
    _put(w, "Red block", "block", "red", (0.04, 0.04, 0.04), 0.18, -0.14, 5)
    return w


DEMOS: dict[str, Callable[[], World]] = {
    "trays": demo_trays,
    "sort-trays": demo_sort_trays,
    "tower": demo_tower,
    "colors": demo_colors,
}


def demo_names() -> list[str]:
    return list(DEMOS)


def demo_world(name: str) -> World:
    try:
        factory = DEMOS[name]
    except KeyError:
        raise SimError(f"unknown demo scene {name!r}; known demos: {', '.join(DEMOS)}") from None
    w = factory()
    w.check()
    return w


# -- random scenes ----------------------------------------------------------------------------------
TRAY_COLORS = ("red", "orange", "yellow", "green", "blue", "purple", "pink", "grey", "white")
BLOCK_COLORS = ("red", "orange", "yellow", "green", "blue", "purple", "pink", "white", "black", "brown")
_EXTRAS: tuple[tuple[str, Kind, tuple[str, ...], tuple[float, float], tuple[float, float]], ...] = (
    # word, kind, colours, (diameter or long side range), (height range)
    ("cup", "cylinder", ("white", "red", "blue", "yellow", "green"), (0.07, 0.08), (0.08, 0.10)),
    ("bottle", "cylinder", ("green", "blue", "white", "brown"), (0.055, 0.065), (0.15, 0.20)),
    ("box", "box", ("black", "white", "brown", "grey"), (0.06, 0.10), (0.025, 0.045)),
)
_MARKER_KEEPOUT_M = 0.035


# Where the simulated UR3's fingertips wait at its home pose (execution.kinematics.UR3_HOME_Q with the
# 2F-85; a test keeps the two in step). Nothing taller than the fingertips stands within the open
# gripper's reach of that point: the arm would start inside it.
HOME_TOOL_XY = (0.2672, 0.1123)
HOME_TOOL_Z = 0.138
_HOME_KEEPOUT_M = 0.075


def _in_home_way(fp: Footprint, top_z: float) -> bool:
    return top_z > HOME_TOOL_Z - 0.02 and fp.contains_point(*HOME_TOOL_XY, tol=_HOME_KEEPOUT_M)


def _clear_spot(world: World, o: SimObject, x: float, y: float, yaw: float, clearance: float) -> bool:
    moved = o.model_copy(update={"x": x, "y": y, "yaw": yaw})
    fp = moved.footprint()
    for mx, my in (BASE_MARKER_XY, WORLD_MARKER_XY):
        if fp.contains_point(mx, my, tol=_MARKER_KEEPOUT_M):
            return False
    if _in_home_way(fp, o.size_m[2]):
        return False
    return not any(fp.overlaps(other.footprint(), clearance) for other in world.placed)


def _table_spot(rng: np.random.Generator, world: World, o: SimObject, clearance: float, tries: int = 300) -> bool:
    for _ in range(tries):
        r = rng.uniform(0.17, 0.43)
        th = math.radians(rng.uniform(-70, 70))
        x, y, yaw = r * math.cos(th), r * math.sin(th), rng.uniform(-math.pi, math.pi)
        if _clear_spot(world, o, x, y, yaw, clearance):
            world.add(o, x, y, yaw)
            return True
    return False


def random_world(seed: int, index: int = 1) -> World:
    """A varied, valid tabletop scene; the same (seed, index) always gives the same scene."""
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, int(index)])
    w = World(name=f"random-{seed}-{index}")
    for color in rng.choice(TRAY_COLORS, size=int(rng.integers(2, 5)), replace=False):
        size = (float(rng.uniform(0.14, 0.18)), float(rng.uniform(0.10, 0.13)), float(rng.uniform(0.035, 0.045)))
        _table_spot(rng, w, make_object(w, f"{color} tray", "tray", str(color), size), clearance=0.03)
    trays = [o for o in w.objects if o.kind == "tray"]
    for _ in range(int(rng.integers(3, 8))):
        color = str(rng.choice(BLOCK_COLORS))
        s = float(rng.uniform(0.03, 0.06))
        size = (s, float(np.clip(s * rng.uniform(0.8, 1.25), 0.03, 0.06)), float(np.clip(s * rng.uniform(0.8, 1.2), 0.03, 0.06)))
        blk = make_object(w, f"{color} block", "block", color, size)
        mode = rng.choice(["table", "tray", "stack"], p=[0.5, 0.25, 0.25])
        if mode == "tray" and trays and _into_tray(rng, w, blk, trays):
            continue
        if mode == "stack" and _onto_stack(rng, w, blk):
            continue
        _table_spot(rng, w, blk, clearance=0.015)
    for _ in range(int(rng.integers(0, 3))):
        word, kind, colors, wide, tall = _EXTRAS[int(rng.integers(len(_EXTRAS)))]
        color = str(rng.choice(colors))
        d, h = float(rng.uniform(*wide)), float(rng.uniform(*tall))
        size = (d, d, h) if kind == "cylinder" else (d, float(rng.uniform(0.04, min(d, 0.06))), h)
        _table_spot(rng, w, make_object(w, f"{color} {word}", kind, color, size), clearance=0.02)
    w.check()
    return w


def _into_tray(rng: np.random.Generator, w: World, blk: SimObject, trays: list[SimObject]) -> bool:
    for _ in range(20):
        tray = trays[int(rng.integers(len(trays)))]
        room_x = tray.size_m[0] / 2 - tray.wall_m - max(blk.size_m[:2]) * 0.75
        room_y = tray.size_m[1] / 2 - tray.wall_m - max(blk.size_m[:2]) * 0.75
        if room_x <= 0 or room_y <= 0:
            continue
        lx, ly = rng.uniform(-room_x, room_x), rng.uniform(-room_y, room_y)
        c, s = math.cos(tray.yaw), math.sin(tray.yaw)
        x, y = tray.x + c * lx - s * ly, tray.y + s * lx + c * ly
        if any(o.support == tray.id and o.footprint().overlaps(blk.model_copy(update={"x": x, "y": y}).footprint(), 0.01) for o in w.placed):
            continue
        try:
            w.add(blk, x, y, tray.yaw + rng.uniform(-0.3, 0.3))
            return True
        except SimError:
            continue
    return False


def _onto_stack(rng: np.random.Generator, w: World, blk: SimObject) -> bool:
    tops = [o for o in w.placed if o.kind == "block" and not w.children(o.id) and len(w.support_chain(o.id)) < 3
            and w.get(w.support_chain(o.id)[-1]).support == "table" and w.get(w.support_chain(o.id)[-1]).kind == "block"]
    if not tops:
        return False
    base = tops[int(rng.integers(len(tops)))]
    x, y = base.x + rng.uniform(-0.004, 0.004), base.y + rng.uniform(-0.004, 0.004)
    yaw = base.yaw + rng.uniform(-0.2, 0.2)
    if _in_home_way(blk.model_copy(update={"x": x, "y": y, "yaw": yaw}).footprint(), base.top_z + blk.size_m[2]):
        return False
    try:
        w.add(blk, x, y, yaw)
        return True
    except SimError:
        return False


# -- resolver ---------------------------------------------------------------------------------------
def load_world(source: str) -> World:
    """The world named by a ``sim:...`` source string (see the module docstring)."""
    kind, _, rest = source.removeprefix("sim:").partition(":")
    if not source.startswith("sim:") or not rest:
        raise SimError(f"not a simulator source {source!r}; use sim:demo:<name>, sim:random:<seed>[:<n>] or sim:file:<path>")
    if kind == "demo":
        return demo_world(rest)
    if kind == "file":
        return World.load(Path(rest))
    if kind == "random":
        m = re.fullmatch(r"(-?\d+)(?::(\d+))?", rest)
        if not m:
            raise SimError(f"bad random scene source {source!r}; use sim:random:<seed>[:<n>] with integers")
        return random_world(int(m.group(1)), int(m.group(2) or 1))
    raise SimError(f"unknown simulator source kind {kind!r} in {source!r}; use demo, random or file")
