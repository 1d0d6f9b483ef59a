"""Trays by their shape (:mod:`plantorv.perception.hollow`): a tray that blocks fill — little floor left
for the segmenter to find enclosed by the rim — is still a tray; a box, alone or with a block on top,
stays a box.

The JSON worlds are closed-loop states after the robot had sorted blocks in the soak (seeds 1008, 1016,
1060, 1170): before this step the filled pink tray and the yellow tray holding yellow blocks were tagged
blocks, and the next attempt lost sight of its tray.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from plantorv.evaluation.simscore import Score
from plantorv.perception.hollow import HollowConfig, is_hollow, measure_hollow
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.world import World
from tests.perception.perception_simworld import perceive_world, tags_by_object

DATA = Path(__file__).parent / "data"


def _perceive(world: World, scale: float) -> tuple[Score, dict[str, str]]:
    sc, scene = perceive_world(world, scale)
    return sc, tags_by_object(sc, scene)


@pytest.mark.parametrize(("name", "tray"), [("hollow_pink_tray_full.json", "pink_tray"),
                                            ("hollow_yellow_tray_same_colour.json", "yellow_tray")])
def test_a_tray_full_of_blocks_is_still_a_tray(name: str, tray: str) -> None:
    sc, tags = _perceive(World.load(DATA / name), 1.0)
    assert tags[tray] == tray.replace("_", " "), tags



@pytest.mark.parametrize(("name", "color"), [("hollow_purple_block_level_with_rim.json", "purple"),
                                             ("hollow_pink_block_level_with_rim.json", "pink")])
def test_a_block_of_the_trays_colour_level_with_its_rim_is_cut_out(name: str, color: str) -> None:
    # Soak seeds 1170 and 1060 after sorting: the block's top was level with the rim, so tray and block
    # were one mask, tagged a block, and the block was lost.
    w = World.load(DATA / name)
    sc, tags = _perceive(w, 1.0)
    ours = [o.id for o in w.objects if o.color == color]
    assert all(tags[i] == w.get(i).name for i in ours), {i: tags[i] for i in ours}

def _box_world(with_block: bool) -> World:
    w = World(name="box")
    w.add(SimObject(id="box", name="white box", kind="box", color="white", rgb=PALETTE["white"],
                    size_m=(0.12, 0.09, 0.04), x=0.30, y=0.0, yaw=0.3))
    w.add(SimObject(id="tray", name="white tray", kind="tray", color="white", rgb=PALETTE["white"],
                    size_m=(0.16, 0.12, 0.04), x=0.30, y=0.2))
    if with_block:
        w.add(SimObject(id="blk", name="red block", kind="block", color="red", rgb=PALETTE["red"],
                        size_m=(0.05, 0.05, 0.05), x=0.31, y=0.01))
    return w


@pytest.mark.parametrize("with_block", [False, True])
def test_a_box_stays_a_box_and_the_empty_tray_a_tray(with_block: bool) -> None:
    _, tags = _perceive(_box_world(with_block), 0.5)
    assert tags["box"] == "white box" and tags["tray"] == "white tray", tags
    if with_block:
        assert tags["blk"] == "red block"


def test_measure_hollow_on_a_synthetic_height_map() -> None:
    # A 16 × 12 cm tray (1 cm walls, 4 cm rim, floor at 5 mm) seen straight down at 2 mm per pixel, and a
    # solid 16 × 12 × 4 cm box: only the tray is hollow; the tray with its floor hidden says nothing.
    px = 0.002
    ys, xs = np.mgrid[0:100, 0:120]
    ab = np.stack([xs * px, ys * px], axis=-1).astype(np.float32)
    outer = (xs >= 20) & (xs < 100) & (ys >= 20) & (ys < 80)
    inner = (xs >= 25) & (xs < 95) & (ys >= 25) & (ys < 75)
    rim = outer & ~inner
    h = np.where(outer, 0.04, 0.0).astype(np.float32)
    h[inner] = 0.005
    valid = np.ones_like(outer)
    cfg = HollowConfig()
    tray = measure_hollow(ab, h, valid, rim, cfg)
    box = measure_hollow(ab, np.where(outer, 0.04, 0.0).astype(np.float32), valid, outer, cfg)
    assert tray is not None and box is not None
    assert tray.cover == 0.0 and tray.floor > 0.9 and is_hollow(tray, cfg)
    assert box.cover > 0.9 and box.floor == 0.0 and not is_hollow(box, cfg)
    assert not is_hollow(measure_hollow(ab, h, valid & ~inner, rim, cfg), cfg)
