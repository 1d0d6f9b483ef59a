"""The named scene catalogue: each fixture's facts and derived relations, plus the sim demo scenes."""

from __future__ import annotations

import json

import pytest

from plantorv.errors import KnowledgeError
from plantorv.io.scenefile import load_scene, scene_from_dict
from plantorv.knowledge.asp import default_consts, parse_consts
from plantorv.knowledge.facts import build_kb, build_state
from plantorv.model.symbolic import Arm, Atom
from tests.knowledge.knowledge_catalogue import SCENES, catalogue, paper_scenes, render

CATALOGUE = catalogue()


def _args(kb, pred):  # type: ignore[no-untyped-def]
    return {tuple(a.args) for a in kb.derived(pred)}


def _same(a: object, b: object, where: str) -> None:
    """Equal JSON values, floats within 1e-9 relative: the generator's trigonometry may differ in the last
    digits between numpy builds, which says nothing about the fixture being stale."""
    if isinstance(a, float) or isinstance(b, float):
        assert isinstance(a, int | float) and isinstance(b, int | float), where
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), where
    elif isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, where


def test_fixture_files_are_current() -> None:
    named = {**{k: v["scene"] for k, v in CATALOGUE.items()}, **paper_scenes()}
    for name, data in named.items():
        path = SCENES / f"{name}.json"
        stored = json.loads(path.read_text(encoding="utf-8"))
        _same(stored, json.loads(render(data)), f"{name} (rerun tests/knowledge/knowledge_catalogue.py)")


@pytest.mark.parametrize("name", sorted(CATALOGUE))
def test_catalogue_scene_relations(name: str) -> None:
    entry = CATALOGUE[name]
    kb = build_kb(load_scene(SCENES / f"{name}.json"))
    for pred, expected in entry["expect"].items():
        got = _args(kb, pred)
        for args in expected:
            assert tuple(args) in got, (name, pred, args, sorted(got))
    for pred, forbidden in entry["absent"].items():
        got = _args(kb, pred)
        if forbidden is None:
            assert not got, (name, pred, sorted(got))
        else:
            for args in forbidden:
                assert tuple(args) not in got, (name, pred, args)


def test_facts_text_has_integer_mm_geometry_and_attributes() -> None:
    kb = build_kb(load_scene(SCENES / "block_in_tray.json"))
    assert "frame(base)." in kb.facts and "table_z(0)." in kb.facts
    assert "object(red_block). type(red_block,block). tag(red_block,\"red block\"). color(red_block,red)." in kb.facts
    assert "pos(red_block,310,-140,25). size(red_block,40,40,40)." in kb.facts
    assert "spread(red_block,2). confidence(red_block,90)." in kb.facts
    assert "arm(arm1). arm_base(arm1,0,0,0). arm_reach(arm1,500,120)." in kb.facts
    # the printed program is itself valid clingo input
    from plantorv.knowledge.asp import solve

    assert solve(kb.text(), rule_files=()).satisfiable


def test_state_is_what_planning_reads() -> None:
    state = build_state(load_scene(SCENES / "between_trays.json"))
    assert {o.symbol for o in state.objects} == {"red_tray", "blue_tray", "orange_block", "green_block"}
    assert all(a.predicate in ("in", "on", "on_table", "clear", "at_region", "room") for a in state.atoms)
    assert {str(a) for a in state.atoms if a.predicate == "room"} == {"room(red_tray)", "room(blue_tray)"}
    (region,) = state.regions
    assert region.symbol == "between_blue_tray_red_tray" and set(region.refs) == {"red_tray", "blue_tray"}
    assert region.center_m[0] == pytest.approx(0.30) and region.center_m[1] == pytest.approx(0.0, abs=1e-9)
    # trays 0.4 m apart centre to centre, 0.15 m deep: gap 0.25 m → radius capped at 0.10 m
    assert region.radius_m == pytest.approx(0.10)
    assert state.object("orange_block").graspable and not state.object("red_tray").graspable
    assert Atom(predicate="matching", args=("orange_block", "red_tray")) not in state.derived


def test_tolerance_override_changes_the_answer() -> None:
    scene = load_scene(SCENES / "stack_of_3.json")
    data = json.loads((SCENES / "stack_of_3.json").read_text())
    data["objects"][1]["position_base_m"][2] += 0.012  # blue block floats 12 mm above the red one
    lifted = scene_from_dict(data)
    assert ("blue_block", "red_block") in _args(build_kb(lifted), "on")
    strict = build_kb(lifted, consts={"z_tol_mm": 5})
    assert ("blue_block", "red_block") not in _args(strict, "on")
    assert ("blue_block", "unsupported") in _args(strict, "inconsistent")
    assert build_kb(scene).consts["z_tol_mm"] == default_consts()["z_tol_mm"] == 15


def test_parse_consts_rejects_unknown_names_and_values() -> None:
    assert parse_consts(["z_tol_mm=20"]) == {"z_tol_mm": 20}
    with pytest.raises(KnowledgeError, match="z_tol_mm"):
        parse_consts(["nope=3"])
    with pytest.raises(KnowledgeError, match="not an integer"):
        parse_consts(["z_tol_mm=abc"])


def test_two_arms_reach_differently() -> None:
    scene = load_scene(SCENES / "two_red_blocks.json")
    kb = build_kb(scene, arms=(Arm(), Arm(symbol="arm2", base_position_m=(0.9, 0.3, 0.0))))
    assert ("green_block", "arm2") in _args(kb, "reachable")
    assert ("green_block",) in _args(kb, "graspable")
    assert ("green_block", "arm1") not in _args(kb, "reachable")


def test_empty_scene_is_a_knowledge_error() -> None:
    with pytest.raises(KnowledgeError, match="no objects"):
        build_state(scene_from_dict({"image_size": {"width": 4, "height": 4}, "objects": []}))


def test_object_without_position_is_unlocated() -> None:
    data = json.loads((SCENES / "block_in_tray.json").read_text())
    data["objects"][3]["position_base_m"] = None
    data["objects"][3]["position_camera_m"] = None
    kb = build_kb(scene_from_dict(data))
    assert ("yellow_block",) in _args(kb, "unlocated")
    assert kb.state.object("yellow_block").position_m is None and not kb.state.object("yellow_block").graspable


@pytest.mark.parametrize("demo", ["trays", "sort-trays", "tower", "colors"])
def test_sim_demo_ground_truth(demo: str) -> None:
    import plantorv.sim.scenes as sim
    from plantorv.sim.scene import scene_from_world

    world = sim.demo_world(demo)
    kb = build_kb(scene_from_world(world, f"sim:demo:{demo}"))
    assert not kb.derived("inconsistent"), kb.derived("inconsistent")
    sym = {kb.table.scene_id(s): s for s in kb.table.symbols()}
    for o in world.placed:
        if o.kind == "tray":
            continue
        s = sym[o.id]
        if o.support == "table":
            assert Atom(predicate="on_table", args=(s,)) in kb.state.atoms, (demo, s)
        elif world.get(o.support).kind == "tray":
            assert Atom(predicate="in", args=(s, sym[o.support])) in kb.state.atoms, (demo, s)
        else:
            assert Atom(predicate="on", args=(s, sym[o.support])) in kb.state.atoms, (demo, s)
    if demo == "tower":  # the paper: a red block in the space between the two trays
        assert Atom(predicate="at_region", args=("red_block", "between_blue_tray_red_tray")) in kb.state.atoms


@pytest.mark.parametrize("seed", [3, 12, 21, 26])
def test_sim_random_worlds_support_relations(seed: int) -> None:
    import plantorv.sim.scenes as sim
    from plantorv.sim.scene import scene_from_world

    world = sim.random_world(seed)
    kb = build_kb(scene_from_world(world))
    sym = {kb.table.scene_id(s): s for s in kb.table.symbols()}
    for o in world.placed:
        if o.kind == "tray":
            continue
        s = sym[o.id]
        if o.support == "table":
            want = Atom(predicate="on_table", args=(s,))
        elif world.get(o.support).kind == "tray":
            want = Atom(predicate="in", args=(s, sym[o.support]))
        else:
            want = Atom(predicate="on", args=(s, sym[o.support]))
        assert want in kb.state.atoms, (seed, want, [str(a) for a in kb.state.atoms if a.args[0] == s])


def test_footprint_width_decides_graspability_of_a_turned_object() -> None:
    data = json.loads((SCENES / "two_red_blocks.json").read_text())
    box = next(o for o in data["objects"] if o["id"] == "x1")
    assert ("big_box",) not in _args(build_kb(scene_from_dict(data)), "fits_gripper")  # 120 mm box sides
    box["footprint_m"] = [0.15, 0.06]  # a 60 mm wide box turned 45°: the gripper turns to meet it
    kb = build_kb(scene_from_dict(data))
    assert "grip_width(big_box,60)." in kb.facts
    assert ("big_box",) in _args(kb, "graspable")


def test_sim_sort_demo_charger_is_graspable() -> None:
    import plantorv.sim.scenes as sim
    from plantorv.sim.scene import scene_from_world

    state = build_state(scene_from_world(sim.demo_world("sort-trays")))
    assert all(o.graspable for o in state.objects if o.type != "tray")
