"""A flat cuboid on the table is a box, not a block, whatever its colour reads as: a grey box 7 cm long and
3 cm high was tagged "white block" beside a white one (the sentence "the white block" became ambiguous).
Blocks of the same colours beside them, and a block 0.67 as tall as long, stay blocks."""

from __future__ import annotations

from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.world import World
from tests.perception.perception_simworld import perceive_world, tags_by_object


def _obj(oid: str, kind: str, color: str, size: tuple[float, float, float], x: float, y: float, yaw: float = 0.4) -> SimObject:
    return SimObject(id=oid, name=f"{color} {kind}", kind=kind, color=color, rgb=PALETTE[color], size_m=size, x=x, y=y, yaw=yaw)  # type: ignore[arg-type]


def test_flat_boxes_are_boxes_and_blocks_stay_blocks() -> None:
    w = World(name="flat", labels=["white block", "black block", "grey box"])
    w.add(_obj("box_a", "box", "grey", (0.067, 0.055, 0.027), 0.28, -0.08))
    w.add(_obj("box_b", "box", "grey", (0.075, 0.05, 0.032), 0.20, 0.12, yaw=1.1))
    w.add(_obj("white", "block", "white", (0.045, 0.045, 0.045), 0.34, 0.10))
    w.add(_obj("black", "block", "black", (0.05, 0.06, 0.04), 0.22, -0.20, yaw=0.2))
    sc, scene = perceive_world(w, 1.0)
    tags = tags_by_object(sc, scene)
    assert tags == {"box_a": "grey box", "box_b": "grey box", "white": "white block", "black": "black block"}, tags
