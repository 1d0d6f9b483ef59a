"""World model: settling, supports, refusals, queries, JSON round-trip, scene sources."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plantorv.errors import SimError
from plantorv.sim.objects import PALETTE, SimObject
from plantorv.sim.scenes import DEMOS, demo_world, load_world, random_world
from plantorv.sim.world import World


def block(oid: str, s: float = 0.04, color: str = "red") -> SimObject:
    return SimObject(id=oid, name=f"{color} block", kind="block", color=color, rgb=PALETTE[color], size_m=(s, s, s))


def tray(oid: str = "t", color: str = "blue") -> SimObject:
    return SimObject(id=oid, name=f"{color} tray", kind="tray", color=color, rgb=PALETTE[color], size_m=(0.16, 0.12, 0.04))


@pytest.fixture
def world() -> World:
    w = World(name="unit")
    w.add(tray("t"), 0.30, 0.15)
    w.add(block("a"), 0.25, -0.10)
    w.add(block("b", color="green"), 0.35, -0.10)
    return w


def test_place_settles_on_tray_floor(world: World) -> None:
    world.hold("a")
    a = world.place("a", 0.31, 0.16, 0.3)
    assert a.support == "t" and a.z == pytest.approx(0.005)
    assert world.top_object_at(0.31, 0.16) is not None and world.top_object_at(0.31, 0.16).id == "a"  # type: ignore[union-attr]
    world.check()


def test_place_settles_on_block_top_and_stacks(world: World) -> None:
    b = world.move("b", 0.251, -0.099)
    assert b.support == "a" and b.z == pytest.approx(0.04)
    world.add(block("c", 0.03, "yellow"), 0.25, -0.10)
    assert world.get("c").support == "b" and world.get("c").z == pytest.approx(0.08)
    assert world.support_chain("c") == ["c", "b", "a"]
    assert world.top_object_at(0.25, -0.10).id == "c"  # type: ignore[union-attr]
    world.check()


def test_place_refuses_tray_wall_and_unstable_and_lift_under_load(world: World) -> None:
    with pytest.raises(SimError, match="wall of tray"):
        world.move("a", 0.30 + 0.08, 0.15)  # straddles the short wall
    assert world.get("a").x == pytest.approx(0.25)  # a failed move leaves the object where it was
    with pytest.raises(SimError, match="not be stable"):
        world.move("b", 0.25 + 0.03, -0.10)  # centre beyond the top face of a
    world.move("b", 0.25, -0.10)
    with pytest.raises(SimError, match="rests on it"):
        world.hold("a")
    with pytest.raises(SimError, match="trays stand on the table"):
        world.move("t", 0.29, -0.10)


def test_place_refuses_off_table_and_non_finite(world: World) -> None:
    with pytest.raises(SimError, match="off the table"):
        world.move("a", 2.0, 0.0)
    with pytest.raises(SimError, match="finite"):
        world.move("a", float("nan"), 0.0)
    assert world.get("a").x == pytest.approx(0.25) and world.held == []


def test_place_requires_hold_and_known_ids(world: World) -> None:
    with pytest.raises(SimError, match="not held"):
        world.place("a", 0.2, 0.0)
    with pytest.raises(SimError, match="no object 'zz'"):
        world.get("zz")
    with pytest.raises(SimError, match="already exists"):
        world.add(block("a"), 0.2, 0.2)
    world.hold("a")
    assert [o.id for o in world.placed] == ["t", "b"]
    assert world.held == ["a"]


def test_copy_is_independent(world: World) -> None:
    c = world.copy()
    c.move("a", 0.31, 0.15)
    assert world.get("a").support == "table" and c.get("a").support == "t"
    c.remove("b")
    assert "b" in world and "b" not in c


def test_check_detects_interpenetration_and_reach() -> None:
    w = World([block("a").model_copy(update={"x": 0.3, "y": 0.0}), block("b").model_copy(update={"x": 0.31, "y": 0.0})])
    with pytest.raises(SimError, match="interpenetrate"):
        w.check()
    far = World([block("a").model_copy(update={"x": 0.6, "y": 0.0})])
    with pytest.raises(SimError, match="reach"):
        far.check()
    far.check(check_reach=False)
    floating = World([block("a").model_copy(update={"x": 0.3, "z": 0.02})])
    with pytest.raises(SimError, match="on the table but"):
        floating.check()


def test_json_round_trip(tmp_path: Path, world: World) -> None:
    world.move("b", 0.25, -0.10)
    world.hold("b")
    back = World.from_json(world.to_json())
    assert back.to_dict() == world.to_dict()
    p = world.save(tmp_path / "w.json")
    assert World.load(p).to_dict() == world.to_dict()
    assert load_world(f"sim:file:{p}").held == ["b"]


def test_load_errors_name_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SimError, match="bad.json: not valid JSON"):
        World.load(bad)
    bad.write_text(json.dumps({"objects": [{"id": "x"}]}))
    with pytest.raises(SimError, match=r"objects\[0\]"):
        World.load(bad)
    with pytest.raises(SimError, match="cannot read"):
        World.load(tmp_path / "missing.json")


def test_demos_are_valid_and_as_specified() -> None:
    for name in DEMOS:
        w = demo_world(name)
        w.check()
        assert set(w.labels) == {o.name for o in w}
    trays = demo_world("trays")
    assert trays.get("blue_block_2").support == "red_tray"
    sort = demo_world("sort-trays")
    assert sort.get("orange_small_box").support == "blue_tray"
    tower = demo_world("tower")
    assert {tower.get("yellow_block").support, tower.get("orange_block").support} == {"red_tray"}
    colors = demo_world("colors")
    assert sorted(o.color for o in colors if o.kind == "block") == ["blue", "blue", "red", "red"]
    for w in (trays, sort, tower, colors):
        for o in w:
            if o.kind == "block":
                assert min(o.size_m[:2]) >= 0.03 and max(o.size_m[:2]) <= 0.06  # fits a 2F-85


def test_random_scenes_valid_varied_deterministic() -> None:
    worlds = [random_world(7, k) for k in range(1, 13)]
    for w in worlds:
        w.check()
        trays = [o for o in w if o.kind == "tray"]
        assert 2 <= len(trays) <= 4 and len({t.color for t in trays}) == len(trays)
        assert all(o.name == f"{o.color} {o.name.split()[-1]}" for o in w)
        for o in w:
            if o.support == "table":
                assert 0.15 <= math.hypot(o.x, o.y) <= 0.45
    assert any(o.support != "table" and w.get(o.support).kind == "tray" for w in worlds for o in w)
    assert any(o.support != "table" and w.get(o.support).kind == "block" for w in worlds for o in w)
    assert random_world(7, 3).to_dict() == worlds[2].to_dict()
    assert random_world(8, 3).to_dict() != worlds[2].to_dict()


def test_load_world_sources() -> None:
    assert load_world("sim:demo:tower").name == "tower"
    assert load_world("sim:random:3:2").to_dict() == random_world(3, 2).to_dict()
    for bad, msg in (("demo:tower", "not a simulator source"), ("sim:demo:nope", "known demos: trays"),
                     ("sim:random:x", "bad random"), ("sim:what:1", "unknown simulator source kind")):
        with pytest.raises(SimError, match=msg):
            load_world(bad)


def test_duplicate_ids_and_bad_sizes_are_refused() -> None:
    with pytest.raises(SimError, match="duplicate object id 'a'"):
        World([block("a"), block("a")])
    with pytest.raises(SimError, match=r"objects\[0\]\.size_m"):
        World.from_dict({"objects": [{**block("a").model_dump(mode="json"), "size_m": [0.04, -1, 0.04]}]})
    with pytest.raises(SimError, match="unsupported world schema"):
        World.from_dict({"schema": "other/9", "objects": []})
    with pytest.raises(SimError, match="cannot read world file"):
        load_world("sim:file:/nonexistent/world.json")


def test_footprint_geometry() -> None:
    from plantorv.geometry.footprint import Footprint

    a = Footprint(0.0, 0.0, 0.02, 0.02, 0.0, circle=False)
    rotated = Footprint(0.045, 0.0, 0.02, 0.02, math.pi / 4, circle=False)  # corner reaches x = 0.0167
    assert a.overlaps(rotated) and not a.overlaps(Footprint(0.05, 0.0, 0.02, 0.02, math.pi / 4, circle=False))
    assert not a.overlaps(Footprint(0.04, 0.0, 0.02, 0.02, 0.0, circle=False))  # touching only
    assert a.overlaps(Footprint(0.04, 0.0, 0.02, 0.02, 0.0, circle=False), clearance=0.001)
    c = Footprint(0.05, 0.05, 0.02, 0.02, 0.0, circle=True)
    assert not a.overlaps(c)  # corner (0.02, 0.02) is 0.042 from the circle centre
    assert Footprint(0, 0, 0.1, 0.1, 0.3, circle=False).contains(c)
    assert not Footprint(0, 0, 0.06, 0.06, 0.0, circle=False).contains(c)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 6), st.floats(0.12, 0.48), st.floats(-0.32, 0.32), st.floats(-3.2, 3.2)), max_size=12))
def test_random_moves_keep_the_world_consistent(moves: list[tuple[int, float, float, float]]) -> None:
    """Whatever a robot tries, a move either succeeds and leaves a consistent world, or fails and changes nothing."""
    w = demo_world("trays")
    ids = [o.id for o in w]
    for k, x, y, yaw in moves:
        before = w.to_dict()
        try:
            moved = w.move(ids[k], x, y, yaw)
        except SimError:
            assert w.to_dict() == before
            continue
        assert (moved.x, moved.y) == (x, y)
        assert w.problems(check_reach=False) == []
        top = w.top_object_at(x, y)
        assert top is not None and (top.id == moved.id or moved.kind == "tray")


def test_random_worlds_leave_the_home_pose_free() -> None:
    """The arm starts at its home pose: nothing taller than its fingertips may stand within the open
    gripper's reach of them, or the first move would start inside an object."""
    import numpy as np

    from plantorv.execution import kinematics
    from plantorv.execution.motion import MotionConfig
    from plantorv.execution.primitives import tool_transform
    from plantorv.sim.scenes import HOME_TOOL_XY, HOME_TOOL_Z

    tcp = kinematics.forward(np.array(kinematics.UR3_HOME_Q), tool_transform(MotionConfig()))[:3, 3]
    assert math.dist(tcp[:2], HOME_TOOL_XY) < 0.002 and abs(tcp[2] - HOME_TOOL_Z) < 0.002
    for seed in range(40000, 40080):
        for o in random_world(seed).placed:
            if o.top_z > HOME_TOOL_Z - 0.02:
                assert not o.footprint().contains_point(*HOME_TOOL_XY, tol=0.07), (seed, o.id)


def test_a_block_above_a_trays_rim_may_overhang_its_wall() -> None:
    # Seed 5052 of the varied soak: a wide block set on a tower beside a tray was refused for the wall
    # 6 cm below it.
    w = World(name="overhang")
    w.add(tray("t"), 0.30, 0.15)  # 0.16 x 0.12, walls 4 cm high: its -x wall is at x = 0.22
    w.add(block("lo", 0.05), 0.19, 0.15)
    w.add(block("mid", 0.04, "green"), 0.19, 0.15)
    top = w.add(block("top", 0.07, "yellow"), 0.20, 0.15)  # reaches 1.5 cm over the wall, 9 cm up
    assert top.support == "mid" and top.z == pytest.approx(0.09)
    w.check()
    with pytest.raises(SimError, match="wall of tray"):
        w.add(block("low", 0.04, "pink"), 0.30, 0.09)  # on the table across the -y wall: below its rim
