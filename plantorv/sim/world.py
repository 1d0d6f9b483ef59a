"""The mutable tabletop world: objects, who rests on what, and the moves a robot can make on it.

Objects are frozen :class:`SimObject` values; the world replaces them when they move. Putting an
object down settles it on whatever is below its footprint (table, tray floor, block top) and records
that support; a placement that would cut into something raises :class:`SimError`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from plantorv.errors import SimError
from plantorv.io.atomic import write_text_atomic
from plantorv.sim.objects import SimObject

WORLD_SCHEMA = "plantorv.sim.world/1"
REACH_MIN_M = 0.15
REACH_MAX_M = 0.45
# The table top in the base frame (the renderer draws this rectangle; beyond it is the floor).
TABLE_X = (-0.45, 1.10)
TABLE_Y = (-0.85, 0.85)
_EPS = 1e-6


class World:
    """A table (z = 0 in the robot base frame) with objects on it."""

    def __init__(self, objects: Iterable[SimObject] = (), name: str = "world", labels: Iterable[str] | None = None) -> None:
        self.name = name
        self._objects: dict[str, SimObject] = {}
        self._held: set[str] = set()
        for o in objects:
            if o.id in self._objects:
                raise SimError(f"duplicate object id {o.id!r} in world {name!r}")
            self._objects[o.id] = o
        self._labels = list(labels) if labels is not None else None

    # -- queries ------------------------------------------------------------------------------------
    @property
    def objects(self) -> list[SimObject]:
        """All objects, in insertion order (held ones included)."""
        return list(self._objects.values())

    @property
    def placed(self) -> list[SimObject]:
        """Objects standing in the scene (not held by the gripper): what a camera sees."""
        return [o for o in self._objects.values() if o.id not in self._held]

    @property
    def held(self) -> list[str]:
        return sorted(self._held)

    @property
    def labels(self) -> list[str]:
        """The scene's closed label list: given explicitly, or the distinct tags in order."""
        if self._labels is not None:
            return list(self._labels)
        seen: dict[str, None] = {}
        for o in self._objects.values():
            seen.setdefault(o.name, None)
        return list(seen)

    def __iter__(self) -> Iterator[SimObject]:
        return iter(self.objects)

    def __len__(self) -> int:
        return len(self._objects)

    def __contains__(self, oid: object) -> bool:
        return oid in self._objects

    def get(self, oid: str) -> SimObject:
        try:
            return self._objects[oid]
        except KeyError:
            known = ", ".join(self._objects) or "none"
            raise SimError(f"no object {oid!r} in world {self.name!r} (objects: {known})") from None

    def children(self, oid: str) -> list[SimObject]:
        """Objects resting directly on ``oid``."""
        return [o for o in self.placed if o.support == oid]

    def support_chain(self, oid: str) -> list[str]:
        """``oid``, its support, that one's support, ... down to (excluding) the table."""
        chain = [oid]
        while (s := self.get(chain[-1]).support) != "table":
            chain.append(s)
        return chain

    def top_object_at(self, x: float, y: float) -> SimObject | None:
        """The highest standing object whose top face (tray: outline) contains (x, y), or None."""
        best: SimObject | None = None
        for o in self.placed:
            if o.footprint().contains_point(x, y) and (best is None or o.surface_z > best.surface_z + _EPS):
                best = o
        return best

    def copy(self) -> World:
        w = World(self.objects, name=self.name, labels=self._labels)
        w._held = set(self._held)
        return w

    # -- mutation -----------------------------------------------------------------------------------
    def add(self, obj: SimObject, x: float | None = None, y: float | None = None, yaw: float | None = None) -> SimObject:
        """Add a new object and let it settle at (x, y, yaw) (default: its own pose)."""
        if obj.id in self._objects:
            raise SimError(f"object id {obj.id!r} already exists in world {self.name!r}")
        self._objects[obj.id] = obj
        self._held.add(obj.id)
        try:
            return self.place(obj.id, obj.x if x is None else x, obj.y if y is None else y, obj.yaw if yaw is None else yaw)
        except SimError:
            del self._objects[obj.id]
            self._held.discard(obj.id)
            raise

    def hold(self, oid: str) -> SimObject:
        """The gripper lifts ``oid`` off its support; nothing may rest on it."""
        o = self.get(oid)
        if oid in self._held:
            raise SimError(f"object {oid!r} is already held")
        on_top = self.children(oid)
        if on_top:
            raise SimError(f"cannot lift {oid!r}: {', '.join(c.id for c in on_top)} rests on it; move that first")
        self._held.add(oid)
        return o

    def remove(self, oid: str) -> SimObject:
        """Take ``oid`` out of the world entirely (it must be free or held)."""
        o = self.get(oid)
        if oid not in self._held:
            self.hold(oid)
        self._held.discard(oid)
        del self._objects[oid]
        return o

    def place(self, oid: str, x: float, y: float, yaw: float = 0.0) -> SimObject:
        """Put a held object down at (x, y, yaw); it settles on whatever is below it."""
        o = self.get(oid)
        if oid not in self._held:
            raise SimError(f"object {oid!r} is not held; hold() it before placing it")
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise SimError(f"placement of {oid!r} must be finite, got ({x}, {y}, {yaw})")
        if not (TABLE_X[0] <= x <= TABLE_X[1] and TABLE_Y[0] <= y <= TABLE_Y[1]):
            raise SimError(f"cannot place {oid!r} at ({x:.3f}, {y:.3f}): off the table (x {TABLE_X}, y {TABLE_Y})")
        moved = o.model_copy(update={"x": float(x), "y": float(y), "yaw": float(yaw)})
        z, support = self._settle(moved)
        moved = moved.model_copy(update={"z": z, "support": support})
        self._objects[oid] = moved
        self._held.discard(oid)
        return moved

    def move(self, oid: str, x: float, y: float, yaw: float = 0.0) -> SimObject:
        """hold + place; on failure the object stays where it was."""
        self.hold(oid)
        try:
            return self.place(oid, x, y, yaw)
        except SimError:
            self._held.discard(oid)
            raise

    def _settle(self, o: SimObject) -> tuple[float, str]:
        """Rest height and support of ``o`` dropped straight down at its (x, y, yaw)."""
        fp = o.footprint()
        z, support = 0.0, "table"
        walls: list[SimObject] = []  # trays whose wall the footprint crosses
        for other in self.placed:
            ofp = other.footprint()
            if not fp.overlaps(ofp):
                continue
            if other.kind == "tray":
                if o.kind == "tray":
                    raise SimError(f"{o.id!r} at ({o.x:.3f}, {o.y:.3f}) would overlap tray {other.id!r}; trays stand on the table")
                if not ofp.shrunk(other.wall_m).contains(fp):
                    walls.append(other)
            h = other.surface_z
            if h > z + _EPS:
                z, support = h, other.id
        # A wall is in the way only of what would come to rest below its rim: a block set on a tower
        # beside a tray may overhang the wall.
        for tray in walls:
            if z < tray.top_z - _EPS:
                raise SimError(
                    f"{o.id!r} at ({o.x:.3f}, {o.y:.3f}) would hit the wall of tray {tray.id!r}; "
                    "place it fully inside the tray or clear of it"
                )
        if support != "table":
            base = self._objects[support]
            if o.kind == "tray":
                raise SimError(f"tray {o.id!r} would rest on {support!r}; trays stand on the table")
            if base.kind != "tray" and not base.footprint().contains_point(o.x, o.y):
                raise SimError(f"{o.id!r} at ({o.x:.3f}, {o.y:.3f}) would not be stable on {support!r}: its centre is off the top face")
            # Everything else under the footprint must be lower, or the object would rest on two things.
            for other in self.placed:
                if other.id != support and other.kind != "tray" and fp.overlaps(other.footprint()) and other.surface_z > z - 0.002:
                    raise SimError(f"{o.id!r} would rest on both {support!r} and {other.id!r}; pick a clear spot")
        return z, support

    # -- validation ---------------------------------------------------------------------------------
    def problems(self, check_reach: bool = True) -> list[str]:
        """Every inconsistency: broken supports, interpenetration, objects out of reach."""
        out: list[str] = []
        placed = self.placed
        for o in placed:
            if o.support == "table":
                if abs(o.z) > _EPS:
                    out.append(f"{o.id} is on the table but its bottom is at z={o.z:.4f}")
            elif o.support not in self._objects or o.support in self._held:
                out.append(f"{o.id} rests on {o.support!r}, which is not in the scene")
            elif abs(o.z - self._objects[o.support].surface_z) > 1e-5:
                out.append(f"{o.id} floats or sinks on {o.support} (z={o.z:.4f})")
            if check_reach and o.support == "table":
                r = math.hypot(o.x, o.y)
                if not REACH_MIN_M - 1e-6 <= r <= REACH_MAX_M + 1e-6 or o.x <= 0:
                    out.append(f"{o.id} at {r:.3f} m from the base is outside the reach band {REACH_MIN_M}-{REACH_MAX_M} m in front")
        for i, a in enumerate(placed):
            for b in placed[i + 1 :]:
                if a.z >= b.top_z - _EPS or b.z >= a.top_z - _EPS:
                    continue  # stacked or apart in height
                if not a.footprint().overlaps(b.footprint()):
                    continue
                tray, inner = (a, b) if a.kind == "tray" else (b, a) if b.kind == "tray" else (None, None)
                if (tray is not None and inner is not None and inner.kind != "tray"
                        and tray.footprint().shrunk(tray.wall_m).contains(inner.footprint())
                        and inner.z >= tray.surface_z - _EPS):
                    continue  # resting inside the tray
                out.append(f"{a.id} and {b.id} interpenetrate")
        return out

    def check(self, check_reach: bool = True) -> None:
        """Raise :class:`SimError` naming the first inconsistency."""
        issues = self.problems(check_reach)
        if issues:
            more = f" (and {len(issues) - 1} more)" if len(issues) > 1 else ""
            raise SimError(f"world {self.name!r} is inconsistent: {issues[0]}{more}")

    # -- serialisation ------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "schema": WORLD_SCHEMA,
            "name": self.name,
            "labels": self.labels,
            "held": self.held,
            "objects": [o.model_dump(mode="json") for o in self._objects.values()],
        }

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)

    @classmethod
    def from_dict(cls, data: Any, source: str = "<world>") -> World:
        if not isinstance(data, dict) or not isinstance(data.get("objects"), list):
            raise SimError(f"{source}: not a world: expected a mapping with an 'objects' list")
        if data.get("schema", WORLD_SCHEMA) != WORLD_SCHEMA:
            raise SimError(f"{source}: unsupported world schema {data.get('schema')!r}; expected {WORLD_SCHEMA!r}")
        objs = []
        for i, raw in enumerate(data["objects"]):
            try:
                objs.append(SimObject.model_validate(raw))
            except ValidationError as exc:
                err = exc.errors()[0]
                where = ".".join(str(p) for p in err.get("loc", ()))
                raise SimError(f"{source}: objects[{i}].{where}: {err.get('msg')}") from exc
        w = cls(objs, name=str(data.get("name", "world")), labels=data.get("labels"))
        w._held = {h for h in data.get("held", []) if h in w._objects}
        w.check(check_reach=False)
        return w

    @classmethod
    def from_json(cls, text: str, source: str = "<world>") -> World:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SimError(f"{source}: not valid JSON: {exc}") from exc
        return cls.from_dict(data, source)

    def save(self, path: str | Path) -> Path:
        return write_text_atomic(path, self.to_json())

    @classmethod
    def load(cls, path: str | Path) -> World:
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SimError(f"{path}: cannot read world file: {exc.strerror if isinstance(exc, OSError) else exc}") from exc
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SimError(f"{path}: not valid JSON: {exc}") from exc
        if isinstance(data, dict) and isinstance(data.get("world"), dict):
            data = data["world"]  # a ground-truth file carries the world it was rendered from
        return cls.from_dict(data, str(path))
