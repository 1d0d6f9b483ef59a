"""room(T) agrees with execution: knowledge says a tray has room exactly when execution's tray search finds a spot.

Both run :func:`plantorv.geometry.placing.tray_search`; these tests check that knowledge feeds it the
same geometry execution does (tray floor and walls, the occupants' turned outlines and heights, the
object gripped across its short side and released above the floor), from the same scene.
"""

from __future__ import annotations

import math
import random
from pathlib import Path

import pytest

from plantorv.errors import ExecutionError
from plantorv.execution import placement
from plantorv.execution.motion import MotionConfig
from plantorv.execution.targets import Belief, ObjectPose
from plantorv.geometry import placing
from plantorv.io.scenefile import load_scene
from plantorv.knowledge import spots
from plantorv.knowledge.facts import KnowledgeBase, build_kb
from plantorv.model.scene import ImageSize, Scene, SceneObject

DATA = Path(__file__).parent / "data"
WALL = placing.TRAY_WALL_M


def _obj(oid: str, tag: str, x: float, y: float, z: float, size: tuple[float, float, float], yaw: float) -> SceneObject:
    """A perceived object: base position (centroid), axis-aligned box, turned footprint."""
    long_m, short_m, h = size
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    color, shape = tag.split()
    return SceneObject(
        id=oid, tag=tag, attributes={"color": color, "shape": shape}, bbox=(0, 0, 10, 10), centroid_px=(5.0, 5.0),
        depth_mm=700.0, depth_method="ground-truth", depth_spread_mm=2.0, position_base_m=(x, y, z),
        size_m=(long_m * c + short_m * s, long_m * s + short_m * c, h), footprint_m=(long_m, short_m), footprint_yaw_rad=yaw,
    )


def _scene(objects: list[SceneObject]) -> Scene:
    return Scene(image_size=ImageSize(width=640, height=480), objects=tuple(objects))


def _execution_finds_spot(scene: Scene, kb: KnowledgeBase, tray_symbol: str, probe_id: str) -> bool:
    """Execution's verdict: tray_spot finds a spot for the probe object whichever grasp choose_grasp took
    (across its short side; a near-square object also across its long side)."""
    belief = Belief.from_scene(scene, {}, kb.state)
    me, tray = belief.poses[probe_id], belief.pose_of(tray_symbol)
    cfg = MotionConfig()
    symbol = next(o.symbol for o in kb.state.objects if o.scene_id == probe_id)
    offsets = [0.0] + ([math.pi / 2] if me.length_m / me.width_m <= placing.ELONGATED_RATIO else [])
    for offset in offsets:
        belief.grasp_offsets[probe_id] = offset
        try:
            placement.tray_spot(belief, symbol, tray_symbol, tray.top_m[2] + cfg.tray_drop_m,
                                min(cfg.finger_depth_m, me.height_m / 2.0), tray.yaw_rad)
        except ExecutionError:
            return False
    return True


def _probe(scene: Scene, size: tuple[float, float, float], oid: str = "probe") -> Scene:
    """The scene plus an object of ``size`` on the table far from every tray."""
    return _scene([*scene.objects, _obj(oid, "white block", 0.05, 0.30, size[2] / 2.0, size, 0.0)])


# --- the soak scene of seed 1017 -----------------------------------------------------------------------------------

def test_soak_1017_yellow_tray_verdicts_match_execution() -> None:
    scene = load_scene(DATA / "room_soak_1017.json")
    kb = build_kb(scene)
    fp = kb.room_footprint_m
    assert fp == pytest.approx((0.0532, 0.0448), abs=5e-4)  # the brown block: the scene's typical object
    assert kb.rooms == {"blue_tray": False, "grey_tray": True, "white_tray": True, "yellow_tray": False}
    for tray, ok in kb.rooms.items():
        # the object the tray's room was decided by, as a fresh object off every tray, put there by execution
        size = kb.room_sizes[tray]
        height = next(o.obj.size_m[2] for o in kb.objects if o.obj.footprint_m is not None and o.obj.size_m is not None
                      and (max(o.obj.footprint_m), min(o.obj.footprint_m)) == size)
        probed = _probe(scene, (size[0], size[1], height))
        assert _execution_finds_spot(probed, build_kb(probed), tray, "probe") == ok, tray
    # the largest graspable object (the 80 x 56 mm brown box) decides the full trays
    assert kb.room_sizes["yellow_tray"] == kb.room_sizes["blue_tray"] == pytest.approx((0.0795, 0.0555), abs=5e-4)
    # The yellow tray (169 x 117 mm floor) holds a 58 x 46 mm block 7 mm off its centre along the long axis:
    # the free strip beside it is 62.0-63.5 mm (the block is turned 2° to the tray), and a 53 mm object
    # needs 53 + 2 x 5 mm object clearance, so execution has no spot, and knowledge agrees.
    assert not kb.rooms["yellow_tray"]


@pytest.mark.parametrize(("size", "room"), [
    ((0.040, 0.040, 0.040), True),  # the old box-of-a-box model said full even for this
    ((0.0525, 0.0448, 0.047), True),  # fits the strip with a millimetre to spare
    ((0.0532, 0.0448, 0.047), False),  # the typical object: 0.6 mm short
    ((0.0603, 0.0554, 0.051), False),  # the other yellow block: 55 mm + 10 mm clearance > the strip
])
def test_soak_1017_yellow_tray_room_depends_on_the_object_as_execution_says(size: tuple[float, float, float], room: bool) -> None:
    scene = load_scene(DATA / "room_soak_1017.json")
    probed = _probe(scene, size)
    kb = build_kb(probed)
    tray = kb.object_facts("yellow_tray").obj
    assert tray.position_base_m is not None and tray.footprint_m is not None and tray.footprint_yaw_rad is not None
    t = placing.Tray(tray.position_base_m[0], tray.position_base_m[1], max(tray.footprint_m), min(tray.footprint_m),
                     tray.footprint_yaw_rad)
    floor_z = tray.position_base_m[2] - (tray.size_m or (0, 0, 0))[2] / 2.0 + WALL
    occ = kb.object_facts("yellow_block_1").obj
    assert occ.position_base_m is not None and occ.size_m is not None
    outline = spots.object_outline(occ.position_base_m[:2], occ.size_m[:2], occ.footprint_m, occ.footprint_yaw_rad, False)
    obs = [*spots.tray_obstacles(t, floor_z, floor_z - WALL + (tray.size_m or (0, 0, 0))[2]),
           placing.Box(outline, occ.position_base_m[2] + occ.size_m[2] / 2.0)]
    assert spots.room_in_tray(t, floor_z, obs, size[:2], size[2]) is room
    assert _execution_finds_spot(probed, kb, "yellow_tray", "probe") is room


# --- genuinely full, genuinely free --------------------------------------------------------------------------------

TRAY_AT = (0.28, -0.05)


def _tray(length: float = 0.178, width: float = 0.128, yaw: float = 0.3, h: float = 0.04) -> SceneObject:
    return _obj("tray", "yellow tray", TRAY_AT[0], TRAY_AT[1], h / 2.0, (length, width, h), yaw)


def _in_tray(oid: str, u: float, v: float, size: tuple[float, float, float], yaw: float = 0.3, rel_yaw: float = 0.0,
             tag: str = "yellow block") -> SceneObject:
    c, s = math.cos(yaw), math.sin(yaw)
    return _obj(oid, tag, TRAY_AT[0] + u * c - v * s, TRAY_AT[1] + u * s + v * c, WALL + size[2] / 2.0, size, yaw + rel_yaw)


BLOCK = (0.045, 0.045, 0.045)


def test_empty_tray_has_room_and_one_block_pushed_to_an_end_leaves_room() -> None:
    kb = build_kb(_probe(_scene([_tray()]), BLOCK))
    assert kb.rooms == {"yellow_tray": True}
    kb = build_kb(_probe(_scene([_tray(), _in_tray("b1", -0.055, 0.0, BLOCK)]), BLOCK))
    assert kb.rooms == {"yellow_tray": True}


def test_four_blocks_fill_the_tray() -> None:
    blocks = [_in_tray(f"b{i}", u, v, BLOCK) for i, (u, v) in enumerate([(-0.04, -0.028), (0.04, -0.028), (-0.04, 0.028), (0.04, 0.028)])]
    scene = _probe(_scene([_tray(), *blocks]), BLOCK)
    kb = build_kb(scene)
    assert kb.rooms == {"yellow_tray": False}
    assert not _execution_finds_spot(scene, kb, "yellow_tray", "probe")


def test_a_block_too_large_for_the_free_area_has_no_room_a_smaller_one_has() -> None:
    occupant = _in_tray("b1", 0.0, 0.0, (0.06, 0.05, 0.045))  # in the middle: 54 mm of floor at either end
    big = _probe(_scene([_tray(), occupant]), (0.06, 0.06, 0.045))
    small = _probe(_scene([_tray(), occupant]), (0.04, 0.04, 0.045))
    assert build_kb(big).rooms["yellow_tray"] is False
    assert build_kb(small).rooms["yellow_tray"] is True


def test_fingers_above_a_low_neighbour_do_not_count_it_but_a_tall_one_blocks_them() -> None:
    # A plate along one long wall leaves a 53 mm strip: a 45 x 40 mm block fits it only with its 40 mm side
    # across, and the fingers closing across that side reach 44 mm either side of its centre. Released 10 mm
    # above the floor, the fingertips are 35 mm up: they pass over a 15 mm plate (and the 25 mm rim), not a
    # 60 mm one.
    tray = _tray(length=0.16, width=0.11, h=0.03)
    for h, room in ((0.015, True), (0.06, False)):
        plate = _in_tray("p1", 0.0, -0.0265, (0.15, 0.047, h), tag="grey box")
        scene = _probe(_scene([tray, plate]), (0.045, 0.040, 0.04))
        kb = build_kb(scene)
        assert kb.rooms["yellow_tray"] is room, h
        assert _execution_finds_spot(scene, kb, "yellow_tray", "probe") is room, h


# --- agreement over generated layouts ------------------------------------------------------------------------------

N_CASES = 300


def _layout(rng: random.Random) -> tuple[Scene, tuple[float, float, float]]:
    length, width = rng.uniform(0.13, 0.21), rng.uniform(0.10, 0.14)
    yaw = rng.uniform(-math.pi, math.pi)
    objs = [_tray(length, width, yaw, rng.uniform(0.03, 0.05))]
    for i in range(rng.randint(0, 3)):
        size = (rng.uniform(0.035, 0.065), rng.uniform(0.03, 0.05), rng.uniform(0.02, 0.06))
        size = (max(size[:2]), min(size[:2]), size[2])
        half = max(size[:2]) / 2.0
        u = rng.uniform(-(length / 2 - WALL - half), length / 2 - WALL - half)
        v = rng.uniform(-(width / 2 - WALL - half), width / 2 - WALL - half)
        objs.append(_in_tray(f"b{i}", u, v, size, yaw, rng.choice([0.0, rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi)])))
    a, b = rng.uniform(0.03, 0.065), rng.uniform(0.03, 0.06)
    probe = (max(a, b), min(a, b), rng.uniform(0.03, 0.06))
    scene = _scene(objs)
    for k in range(4):  # four equal objects on the table: the typical object of the scene is the probe
        scene = _probe(scene, probe, f"probe{k}")
    return scene, probe


def test_room_agrees_with_executions_tray_search_on_generated_layouts() -> None:
    rng = random.Random(20261213)
    agree, rooms, disagreements = 0, 0, []
    for case in range(N_CASES):
        scene, probe = _layout(rng)
        kb = build_kb(scene)
        assert kb.room_footprint_m == pytest.approx(probe[:2])
        knows = kb.rooms["yellow_tray"]
        finds = _execution_finds_spot(scene, kb, "yellow_tray", "probe0")
        rooms += knows
        if knows == finds:
            agree += 1
        else:
            disagreements.append((case, knows, finds))
    assert 0.2 * N_CASES < rooms < 0.9 * N_CASES  # the layouts test both verdicts
    # Both layers run the same search on the same outlines: no disagreement is expected in either direction
    # (knowledge would be the conservative one only for objects just outside a tray, which it ignores beyond
    # 60 mm while execution looks 150 mm out; these layouts have none).
    assert agree == N_CASES, disagreements


def test_an_occupant_pose_is_read_the_same_by_both_layers() -> None:
    # knowledge's outline of an occupant is the rectangle execution builds from the same scene object
    obj = _in_tray("b1", 0.01, -0.02, (0.05, 0.045, 0.04), rel_yaw=0.2)
    kb = build_kb(_scene([_tray(), obj]))
    pose: ObjectPose = Belief.from_scene(kb.scene, {}, kb.state).poses["b1"]
    assert obj.position_base_m is not None and obj.size_m is not None
    f = spots.object_outline(obj.position_base_m[:2], obj.size_m[:2], obj.footprint_m, obj.footprint_yaw_rad, False)
    assert (f.cx, f.cy, f.hx, f.hy) == pytest.approx((*pose.xy, pose.length_m / 2, pose.width_m / 2))
    assert math.cos(2 * (f.yaw - pose.yaw_rad)) == pytest.approx(1.0)
