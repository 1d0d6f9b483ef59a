"""Stacks of one colour (:mod:`plantorv.perception.segmenters.geometric_stacks`): where the lower block's
top shows beside the upper one, the stack is two objects; a single tall block is not cut.

Before this step the white-on-white and green-on-green stacks of random scenes 1 and 38 were one mask.
"""

from __future__ import annotations

import pytest
from perception_simworld import perceive_world, tags_by_object

from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.world import World


def _block(oid: str, color: str, side: float, height: float) -> SimObject:
    return SimObject(id=oid, name=f"{color} block", kind="block", color=color, rgb=PALETTE[color],
                     size_m=(side, side, height), x=0.0, y=0.0)


def _perceive(w: World, scale: float) -> tuple[dict[str, str], int]:
    sc, scene = perceive_world(w, scale, seed=3)
    return tags_by_object(sc, scene), len(scene.objects)


@pytest.mark.parametrize(("color", "scale", "yaw"), [("white", 1.0, 0.2), ("green", 0.5, 0.0), ("red", 0.5, 0.35)])
def test_a_stack_of_one_colour_is_two_objects(color: str, scale: float, yaw: float) -> None:
    w = World(name="stack")
    w.add(_block("low", color, 0.06, 0.05), 0.30, 0.05, 0.1)
    w.add(_block("high", color, 0.042, 0.04), 0.302, 0.051, 0.1 + yaw)
    w.add(_block("other", "blue", 0.04, 0.04), 0.30, -0.12, 0.0)
    tags, n = _perceive(w, scale)
    assert tags == {"low": f"{color} block", "high": f"{color} block", "other": "blue block"}, tags
    assert n == 3


def test_a_single_tall_block_is_not_cut() -> None:
    w = World(name="tall")
    w.add(_block("tall", "yellow", 0.05, 0.06), 0.30, 0.05, 0.3)
    w.add(_block("other", "blue", 0.04, 0.04), 0.30, -0.12, 0.0)
    tags, n = _perceive(w, 0.5)
    assert tags == {"tall": "yellow block", "other": "blue block"} and n == 2, tags


@pytest.mark.parametrize("top", ["orange", "pink"])
def test_a_black_block_under_another_is_its_own_object(top: str) -> None:
    # Black plastic returns depth only in patches; those pixels once joined the block resting on it.
    w = World(name="black")
    w.add(_block("black", "black", 0.045, 0.04), 0.26, 0.10, 0.2)
    w.add(_block("up", top, 0.045, 0.045), 0.262, 0.101, 0.3)
    w.add(_block("other", "blue", 0.04, 0.04), 0.30, -0.12, 0.0)
    tags, n = _perceive(w, 1.0)
    assert tags == {"black": "black block", "up": f"{top} block", "other": "blue block"}, tags
    assert n == 3


def test_the_colour_attribute_agrees_with_the_tag() -> None:
    # Random scene 4: the white block under a yellow one shows only shaded sides, which measure grey; its
    # tag is the listed "white block", and the colour the knowledge layer matches trays by must say white.
    from plantorv.sim.scenes import random_world

    sc, scene = perceive_world(random_world(4, 1), 1.0, seed=4)
    low = next(scene.get(m.pred_id) for m in sc.matches if m.gt_id == "white_block" and m.pred_id)
    assert low.tag == "white block" and low.attributes.color == "white", (low.tag, low.attributes, low.description)
