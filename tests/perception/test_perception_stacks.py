"""Stacks of one colour (:mod:`plantorv.perception.segmenters.geometric_stacks`): where the lower block's
top shows beside the upper one, the stack is two objects; a single tall block is not cut.

Before this step the white-on-white and green-on-green stacks of random scenes 1 and 38 were one mask.
"""

from __future__ import annotations

import pytest

from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.world import World
from tests.perception.perception_simworld import perceive_world, tags_by_object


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


def _on_pairs(w: World, scale: float) -> tuple[set[tuple[str, str]], dict[str, tuple[float, float]]]:
    """The derived on(A, B) pairs and each block's base-frame bottom and top, by ground-truth id (every
    block of these worlds has its own colour, which names it)."""
    from plantorv.knowledge.facts import build_state

    _, scene = perceive_world(w, scale, seed=5)
    by_colour = {o.color: o.id for o in w.placed}
    state = build_state(scene)
    gt = {o.symbol: by_colour.get(scene.get(o.scene_id).attributes.color or "", "?") for o in state.objects}
    pairs = {(gt[a.args[0]], gt[a.args[1]]) for a in state.atoms if a.predicate == "on"}
    z = {}
    for o in scene.objects:
        if o.position_base_m and o.size_m:
            c, h = o.position_base_m[2], o.size_m[2]
            z[by_colour.get(o.attributes.color or "", "?")] = (c - h / 2, c + h / 2)
    return pairs, z


@pytest.mark.parametrize(("low_side", "high_side"), [(0.05, 0.05), (0.038, 0.055)])
def test_a_block_whose_top_the_one_on_it_hides_still_carries_it(low_side: float, high_side: float) -> None:
    # Random worlds 40090 and 40019: under a block as wide or wider, the lower one shows only its front
    # faces, a strip that holds neither the upper block's centre nor its own; the upper block was then
    # measured down to the table and read as standing there.
    w = World(name="hidden-top")
    w.add(_block("low", "green", low_side, 0.05), 0.30, 0.10, 0.1)
    w.add(_block("high", "blue", high_side, 0.055), 0.301, 0.10, 0.15)
    w.add(_block("other", "red", 0.04, 0.04), 0.30, -0.12, 0.0)
    pairs, z = _on_pairs(w, 1.0)
    assert pairs == {("high", "low")}, pairs
    assert z["low"][0] == pytest.approx(0.0, abs=0.006) and z["low"][1] == pytest.approx(0.05, abs=0.008)
    assert z["high"][0] == pytest.approx(0.05, abs=0.008) and z["high"][1] == pytest.approx(0.105, abs=0.006)


def test_a_tower_of_three_under_wide_blocks_is_three_on_pairs() -> None:
    w = World(name="tower3")
    w.add(_block("a", "blue", 0.04, 0.04), 0.22, 0.03, 0.0)
    w.add(_block("b", "brown", 0.04, 0.04), 0.221, 0.03, 0.05)
    w.add(_block("c", "green", 0.055, 0.06), 0.22, 0.031, 0.1)
    w.add(_block("other", "red", 0.04, 0.04), 0.30, -0.12, 0.0)
    pairs, z = _on_pairs(w, 1.0)
    assert pairs == {("b", "a"), ("c", "b")}, pairs
    assert z["c"][1] == pytest.approx(0.14, abs=0.006)


def test_a_small_block_on_a_tower_is_on_it_not_a_tall_block_on_the_table() -> None:
    # Random world 40003: table pixels caught at the far edge of the top block's face put its lowest
    # visible point on the table, so it was measured as a 15 cm block standing there.
    w = World(name="small-top")
    w.add(_block("a", "orange", 0.058, 0.06), 0.114, -0.289, 0.0)
    w.add(_block("b", "green", 0.052, 0.057), 0.114, -0.288, 0.1)
    w.add(_block("c", "white", 0.034, 0.035), 0.114, -0.291, 0.2)
    w.add(_block("other", "red", 0.04, 0.04), 0.30, -0.12, 0.0)
    pairs, z = _on_pairs(w, 1.0)
    assert pairs == {("b", "a"), ("c", "b")}, pairs
    assert z["c"][0] == pytest.approx(0.117, abs=0.008)


def test_a_wider_block_on_a_narrower_one_of_its_colour_is_two_objects() -> None:
    # Random world 40018: the upper purple block hides the lower one's top face entirely, so no second
    # top face shows; the outline still steps out where the upper block starts. (Full resolution only: at
    # half resolution the outline's width per 5 mm band is too coarse to call the upper part flat.)
    scale = 1.0
    w = World(name="overhang")
    w.add(_block("base", "blue", 0.04, 0.036), 0.08, 0.16, 0.0)
    w.add(SimObject(id="low", name="purple block", kind="block", color="purple", rgb=PALETTE["purple"],
                    size_m=(0.041, 0.035, 0.048), x=0.0, y=0.0), 0.08, 0.16, 0.1)
    w.add(SimObject(id="high", name="purple block", kind="block", color="purple", rgb=PALETTE["purple"],
                    size_m=(0.058, 0.047, 0.06), x=0.0, y=0.0), 0.078, 0.163, 0.15)
    w.add(_block("other", "red", 0.04, 0.04), 0.30, -0.12, 0.0)
    tags, n = _perceive(w, scale)
    assert n == 4, tags
    assert tags["high"] == "purple block" and tags["low"] == "purple block", tags


def test_a_wider_block_on_a_narrower_one_standing_on_the_table_is_two_objects() -> None:
    # Varied soak seed 5183: a 42 x 40 mm brown block turned on a 32 x 31 mm one on the table. The stack's
    # lowest 15 mm had no depth and the outline steps out by only ~11 mm: it was one 81 mm-tall "brown block",
    # the plan moved the pair as one, and the block found under it later had no room left in the tray.
    from plantorv.sim.scenes import random_world

    w = random_world(5183, 1)
    assert w.get("brown_block_3").support == "brown_block_2" and w.get("brown_block_2").support == "table"
    sc, scene = perceive_world(w, 1.0, seed=5184)
    found = {m.gt_id for m in sc.matches if m.pred_id}
    assert {"brown_block_2", "brown_block_3"} <= found, tags_by_object(sc, scene)
    high = scene.get(next(m.pred_id for m in sc.matches if m.gt_id == "brown_block_3"))
    assert high.size_m is not None and high.size_m[2] == pytest.approx(0.044, abs=0.008)


def test_blocks_of_neighbouring_colours_and_one_size_stacked_are_two_objects() -> None:
    # One hue and one outline: only the colour of the faces changes, at one height. World 40045: an orange
    # block on a brown one on a white one was seen as a tall "orange block" on the white one.
    w = World(name="hues")
    for oid, color, size, x, y, yaw in (("white", "white", (0.0377, 0.0404, 0.0398), 0.292, 0.2054, -0.489),
                                        ("brown", "brown", (0.0318, 0.0382, 0.03), 0.2954, 0.2016, -0.5),
                                        ("orange", "orange", (0.0346, 0.03, 0.0371), 0.2915, 0.201, -0.477)):
        w.add(SimObject(id=oid, name=f"{color} block", kind="block", color=color, rgb=PALETTE[color], size_m=size), x, y, yaw)
    w.add(_block("other", "blue", 0.04, 0.04), 0.30, -0.12, 0.0)
    assert w.get("orange").support == "brown" and w.get("brown").support == "white"
    sc, scene = perceive_world(w, 1.0, seed=3)
    found = {m.gt_id for m in sc.matches if m.pred_id}
    assert len(scene.objects) == 4 and found == {"white", "brown", "orange", "other"}, tags_by_object(sc, scene)


def test_a_block_beside_one_of_its_colour_raised_on_another_keeps_its_own_outline() -> None:
    # Varied soak seed 5036: the pink block on the table behind a pink block raised on a brown one was cut
    # off with a band of the raised block's side (the cut lay 21 mm above its top), measured 18 cm long,
    # and sent into a tray it "did not fit".
    w = World(name="beside")
    w.add(SimObject(id="brown", name="brown block", kind="block", color="brown", rgb=PALETTE["brown"],
                    size_m=(0.0403, 0.0335, 0.0479), x=0.2939, y=-0.2152, yaw=2.477))
    w.add(SimObject(id="raised", name="pink block", kind="block", color="pink", rgb=PALETTE["pink"],
                    size_m=(0.0577, 0.0542, 0.06), x=0.2923, y=-0.2131, yaw=2.458))
    w.add(SimObject(id="low", name="pink block", kind="block", color="pink", rgb=PALETTE["pink"],
                    size_m=(0.0464, 0.0513, 0.0377), x=0.1854, y=-0.261, yaw=1.672))
    assert w.get("raised").support == "brown"
    sc, scene = perceive_world(w, 1.0, seed=0)
    low = scene.get(next(m.pred_id for m in sc.matches if m.gt_id == "low" and m.pred_id))
    assert low.tag == "pink block" and low.footprint_m is not None and low.position_base_m is not None
    assert max(low.footprint_m) < 0.06  # was 0.18
    assert abs(low.position_base_m[0] - 0.1854) < 0.01 and abs(low.position_base_m[1] + 0.261) < 0.01


def _hidden_support_world(case: str) -> World:
    w = World(name=f"hidden-{case}")
    rows = {
        # Varied soak seed 5067: a 3 cm blue block under a 5 cm yellow one shows a 1.5 cm band at its foot.
        "5067": [("low", "blue", (0.0331, 0.0304, 0.0327), 0.251, -0.1474, 1.21),
                 ("up", "yellow", (0.0513, 0.0546, 0.0478), 0.2509, -0.1444, 1.011)],
        # Seed 5034: the band's shaded part joins the yellow block above it; a red block tops the tower.
        "5034": [("low", "pink", (0.0362, 0.0306, 0.033), 0.1284, 0.2131, -0.739),
                 ("up", "yellow", (0.0547, 0.0452, 0.06), 0.1287, 0.2125, -0.543),
                 ("top", "red", (0.0399, 0.0385, 0.0353), 0.1307, 0.2146, -0.353)],
    }[case]
    for oid, color, size, x, y, yaw in rows:
        w.add(SimObject(id=oid, name=f"{color} block", kind="block", color=color, rgb=PALETTE[color], size_m=size,
                        x=x, y=y, yaw=yaw))
    w.add(_block("other", "green", 0.04, 0.04), 0.30, -0.02, 0.2)
    return w


@pytest.mark.parametrize("case", ["5067", "5034"])
def test_a_small_block_out_of_sight_under_a_wider_one_is_found_by_the_band_at_its_foot(case: str) -> None:
    w = _hidden_support_world(case)
    assert w.get("up").support == "low"
    sc, scene = perceive_world(w, 1.0, seed=int(case) + 1)
    tags = tags_by_object(sc, scene)
    low = w.get("low")
    assert tags["low"] == low.name, tags
    assert len(scene.objects) == len(w.placed)  # nothing else added
    seen = scene.get(next(m.pred_id for m in sc.matches if m.gt_id == "low" and m.pred_id))
    assert seen.position_base_m is not None and seen.size_m is not None
    assert seen.size_m[2] == pytest.approx(low.height, abs=0.008)  # up to the foot of what it carries
    from plantorv.knowledge.facts import build_kb

    up_sym = next(o.symbol for o in build_kb(scene).state.objects
                  if o.scene_id == next(m.pred_id for m in sc.matches if m.gt_id == "up"))
    low_sym = next(o.symbol for o in build_kb(scene).state.objects if o.scene_id == seen.id)
    assert any(a.predicate == "on" and a.args == (up_sym, low_sym) for a in build_kb(scene).state.atoms)
