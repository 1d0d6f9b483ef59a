"""``plantorv bt`` and ``plantorv execute`` end to end, and their one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from plantorv.io.scenefile import save_scene
from plantorv.sim.world import World
from tests.conftest import assert_one_line_error
from tests.execution.execfixtures import scene_from_world, sort_plan, sort_world


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    w = sort_world()
    world = tmp_path / "world.json"
    w.save(world)
    scene = tmp_path / "scene.json"
    save_scene(scene_from_world(w, source=f"sim:file:{world}"), scene)
    plan = tmp_path / "plan.json"
    plan.write_text(sort_plan(w).model_copy(update={"scene_file": "scene.json", "validated": True}).model_dump_json(indent=2))
    return {"world": world, "scene": scene, "plan": plan, "dir": tmp_path}


def test_bt_prints_unicode_and_writes_xml_and_dot(cli, files) -> None:  # type: ignore[no-untyped-def]
    r = cli("bt", files["plan"])
    assert r.code == 0 and "a0 move_to_tray(b_red, t_red) @arm1" in r.out
    out = files["dir"] / "plan.xml"
    r = cli("bt", files["plan"], "--format", "xml", "-o", out)
    assert r.code == 0 and out.read_text().startswith("<?xml") and 'BTCPP_format="4"' in out.read_text()
    r = cli("bt", files["plan"], "--format", "dot")
    assert r.code == 0 and "digraph" in r.out
    r = cli("bt", files["plan"], "--format", "ascii")
    assert r.code == 0 and r.out.isascii()


def test_bt_bad_inputs(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    assert_one_line_error(cli("bt", tmp_path / "nope.json"), "nope.json", "plan file not found")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert_one_line_error(cli("bt", bad), "bad.json", "not valid JSON")
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"domain": "d", "actions": [{"index": 0}]}))
    assert_one_line_error(cli("bt", wrong), "wrong.json", "actions.0")
    assert_one_line_error(cli("bt", files["plan"], "--format", "gif"), "--format", "gif")
    assert_one_line_error(cli("bt", files["plan"], "--format", "svg"), "--out")
    png = tmp_path / "t.png"
    r = cli("bt", files["plan"], "--format", "png", "-o", png)
    import shutil

    if shutil.which("dot") is None:
        assert_one_line_error(r, "graphviz")
        assert not png.exists()


def test_execute_sim_moves_the_world_and_saves_it(cli, files) -> None:  # type: ignore[no-untyped-def]
    out = files["dir"] / "after.json"
    report = files["dir"] / "report.json"
    r = cli("execute", files["plan"], "--robot", "sim", "--world-out", out, "--report", report, "--speed", "0.25")
    assert r.code == 0, r.err
    assert "succeeded: 2 actions" in r.out
    after = World.load(out)
    assert after.get("b_red").support == "t_red" and after.get("b_blue").support == "t_blue"
    data = json.loads(report.read_text())
    assert data["success"] and [a["status"] for a in data["actions"]] == ["success", "success"]
    assert data["goal_reached"] and "in(b_red,t_red)" in data["final_atoms"]


def test_execute_mock_fault_reports_the_failed_action(cli, files) -> None:  # type: ignore[no-untyped-def]
    r = cli("execute", files["plan"], "--robot", "mock:protective_stop")
    assert_one_line_error(r, "action a0 move_to_tray(b_red, t_red) failed", "protective stop", "robot was stopped")
    assert "FAILED" in r.out


def test_execute_ur3_defaults_to_a_dry_run(cli, files) -> None:  # type: ignore[no-untyped-def]
    r = cli("execute", files["plan"], "--robot", "ur3://127.0.0.33")
    assert r.code == 0, r.err
    assert "dry run: nothing was sent" in r.out
    assert r.out.count("moveL [") == 20 and "close gripper" in r.out


def test_execute_ur3_refuses_without_a_terminal_or_yes(cli, files, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import sys

    monkeypatch.setattr(sys.stdin, "isatty", lambda: False, raising=False)
    r = cli("execute", files["plan"], "--robot", "ur3://127.0.0.33", "--execute")
    assert_one_line_error(r, "refusing to move a real robot", "--yes")


def test_execute_ur3_with_yes_reports_unreachable_robot(cli, files) -> None:  # type: ignore[no-untyped-def]
    r = cli("execute", files["plan"], "--robot", "ur3://127.0.0.33", "--execute", "--yes")
    assert_one_line_error(r, "cannot reach 127.0.0.33:30004")


def test_execute_bad_inputs(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    assert_one_line_error(cli("execute", files["plan"], "--robot", "kuka"), "unknown robot 'kuka'")
    assert_one_line_error(cli("execute", files["plan"], "--speed", "0"), "--speed")
    assert_one_line_error(cli("execute", files["plan"], "--robot", "mock:bogus"), "unknown mock fault")
    no_scene = tmp_path / "ns.json"
    no_scene.write_text(sort_plan(sort_world()).model_dump_json())
    assert_one_line_error(cli("execute", no_scene), "--scene")
    real = tmp_path / "real_scene.json"
    save_scene(scene_from_world(sort_world(), source="photo.png"), real)
    assert_one_line_error(cli("execute", no_scene, "--scene", real, "--robot", "sim"), "not a simulator scene")


def test_execute_live_prints_the_tree_as_it_changes(cli, files) -> None:  # type: ignore[no-untyped-def]
    r = cli("execute", files["plan"], "--robot", "mock", "--live")
    assert r.code == 0, r.err
    snapshots = r.out.count("-- tick ")
    assert snapshots > 5 and "a1 motion" in r.out


def test_execute_dry_run_for_sim_prints_poses_and_moves_nothing(cli, files) -> None:  # type: ignore[no-untyped-def]
    out = files["dir"] / "after.json"
    r = cli("execute", files["plan"], "--dry-run", "--world-out", out)
    assert r.code == 0 and "pick b_red" in r.out and "place b_blue -> t_blue" in r.out
    assert not out.exists()


def test_dry_run_flags_targets_the_robot_would_refuse(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from tests.execution.execfixtures import block, tray

    w = World(name="far")
    for o in (tray("t_red", "red", 0.30, 0.18), tray("t_blue", "blue", 0.30, -0.18), block("b_red", "red", 0.48, 0.0), block("b_blue", "blue", 0.3, 0.0)):
        w.add(o)
    scene = tmp_path / "far.json"
    save_scene(scene_from_world(w, source="photo"), scene)
    r = cli("execute", files["plan"], "--scene", scene, "--robot", "ur3://127.0.0.33")
    assert_one_line_error(r, "would be refused", "pick b_red")
    assert "REFUSED a0" in r.out


def test_execute_ur3_refuses_an_unvalidated_plan(cli, files, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    raw = json.loads(files["plan"].read_text())
    raw["validated"] = False
    unvalidated = files["dir"] / "unvalidated.json"
    unvalidated.write_text(json.dumps(raw))
    assert_one_line_error(cli("execute", unvalidated, "--robot", "ur3://127.0.0.33", "--execute", "--yes"), "not validated")


def test_execute_a_plan_made_from_a_sim_source_without_scene_flag(tmp_path: Path, cli) -> None:  # type: ignore[no-untyped-def]
    plan_file = tmp_path / "p.json"
    r = cli("plan", "sim:demo:colors", "put the red blocks in the red tray", "-o", str(plan_file))
    assert r.code == 0, r.err
    r = cli("execute", str(plan_file), "--robot", "sim")
    assert r.code == 0, r.err
    assert "succeeded" in r.out
