"""`plantorv pddl` and `plantorv plan` end to end on a scene file (real knowledge layer, real engines)."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import cv2
import pytest

from plantorv.model.plan import Plan
from tests.conftest import assert_one_line_error

TRAY = (0.20, 0.15, 0.05)
BLOCK = (0.04, 0.04, 0.04)


def _obj(oid: str, color: str, shape: str, xy: tuple[float, float], bottom: float, size: tuple[float, float, float]) -> dict:  # type: ignore[type-arg]
    return {
        "id": oid, "tag": f"{color} {shape}", "description": "", "attributes": {"color": color, "shape": shape},
        "bbox": [100, 100, 40, 40], "centroid_px": [120.0, 120.0], "depth_mm": 700.0,
        "depth_method": "ground-truth", "depth_spread_mm": 2.0, "position_camera_m": [xy[0], xy[1], 0.7],
        "position_base_m": [xy[0], xy[1], bottom + size[2] / 2.0], "size_m": list(size), "confidence": 0.9,
    }


@pytest.fixture
def scene_file(tmp_path: Path) -> Path:
    objs = [
        _obj("t1", "red", "tray", (0.30, 0.18), 0.0, TRAY),
        _obj("t2", "blue", "tray", (0.30, -0.18), 0.0, TRAY),
        _obj("b1", "red", "block", (0.20, 0.0), 0.0, BLOCK),
        _obj("b2", "blue", "block", (0.20, 0.08), 0.0, BLOCK),
        _obj("b3", "yellow", "block", (0.20, 0.08), 0.04, BLOCK),  # on the blue block
    ]
    p = tmp_path / "scene.json"
    p.write_text(json.dumps({"image_size": {"width": 640, "height": 480}, "objects": objs}))
    return p


def test_planning_cli_pddl_writes_files_other_planners_read(cli, scene_file: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from unified_planning.io import PDDLReader

    out = tmp_path / "pddl"
    r = cli("pddl", scene_file, "--goal", "in(red_block,red_tray), in(blue_block,blue_tray)", "-o", out)
    assert r.code == 0, r.err
    assert "domain tabletop" in r.out  # the blue block has the yellow one on it: not pure tray sorting
    p = PDDLReader().parse_problem(str(out / "domain.pddl"), str(out / "problem.pddl"))
    assert {o.name for o in p.all_objects} >= {"red_block", "blue_block", "yellow_block", "arm1"}
    # another planner on the files alone: the LPG-td binary (it checks the problem names the domain)
    from importlib import resources

    lpg = Path(str(resources.files("up_lpg").joinpath("lpg")))
    run = subprocess.run([str(lpg), "-o", str(out / "domain.pddl"), "-f", str(out / "problem.pddl"), "-n", "1",
                          "-seed", "1", "-out", str(out / "lpg.plan")], capture_output=True, text=True, timeout=60)
    assert "needs another domain" not in run.stdout
    steps = [ln for ln in (out / "lpg.plan").read_text().splitlines() if ln[:1].isdigit()]
    assert any("PUT_IN_TRAY" in ln.upper() for ln in steps), run.stdout[-500:]


def test_planning_cli_plan_writes_validated_plan_and_views(cli, scene_file: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out, txt, png = tmp_path / "plan.json", tmp_path / "plan.pddl", tmp_path / "gantt.png"
    r = cli("plan", scene_file, "--goal", "on(red_block,blue_block)", "-o", out, "--pddl-plan", txt,
            "--gantt", png, "--timeline", "--arms", "2")
    assert r.code == 0, r.err
    plan = Plan.model_validate_json(out.read_text())
    assert plan.validated and plan.domain == "stacking" and plan.symbols["red_block"] == "b1"
    assert any(a.name == "unstack" and a.parameters[1] == "yellow_block" for a in plan.actions)
    lines = [ln for ln in txt.read_text().splitlines() if not ln.startswith(";")]
    assert len(lines) == len(plan.actions) and all(":" in ln and ln.endswith("]") for ln in lines)
    img = cv2.imread(str(png))
    assert img is not None and img.shape[1] == 1000
    assert "makespan" in r.out and "stack(" in r.out


def test_planning_cli_instruction_uses_the_goal_parser(cli, scene_file: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "plan.json"
    r = cli("plan", scene_file, "put the red block in the red tray", "-o", out)
    assert r.code == 0, r.err
    plan = Plan.model_validate_json(out.read_text())
    assert plan.validated and any(a.predicate == "in" for a in plan.goal)


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (("--goal", "in(red_block,red_tray)", "--planner", "nope"), ("unknown planner backend 'nope'",)),
        (("--goal", "in(red_block,red_tray)", "--timeout", "0"), ("--timeout must be positive",)),
        (("--goal", "in(red_block, "), ("--goal", "cannot read goal atoms")),
        (("--goal", "in(ghost_block,red_tray)"), ("ghost_block", "not an object")),
        (("--goal", "in(red_block,red_tray)", "--domain", "stacking"), ("domain stacking cannot express",)),
    ],
)
def test_planning_cli_bad_input_is_one_line(cli, scene_file: Path, tmp_path: Path, args, needles) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "plan.json"
    r = cli("plan", scene_file, *args, "-o", out)
    assert_one_line_error(r, *needles)
    assert not out.exists()


def test_planning_cli_missing_scene_file(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    r = cli("plan", tmp_path / "none.json", "--goal", "in(a,b)", "-o", tmp_path / "p.json")
    assert_one_line_error(r, "none.json", "not found")


@pytest.mark.parametrize(
    ("source", "instruction", "domain", "expect"),
    [
        ("sim:demo:colors", "put each block in the tray of its colour", "tray-sorting", "in(blue_block_1,blue_tray)"),
        ("sim:demo:tower", "build a tower of red, orange, yellow", "tabletop", "on(orange_block,red_block)"),
        ("sim:demo:tower", "put the orange block between the two trays", "tabletop",
         "at_region(orange_block,between_blue_tray_red_tray)"),
    ],
)
def test_planning_cli_paper_demos_through_knowledge_and_sim(cli, tmp_path: Path, source: str, instruction: str,  # type: ignore[no-untyped-def]
                                                            domain: str, expect: str) -> None:
    from tests.planning.scenes import final_state

    out = tmp_path / "plan.json"
    r = cli("plan", source, instruction, "-o", out)
    assert r.code == 0, r.err
    plan = Plan.model_validate_json(out.read_text())
    assert plan.validated and plan.domain == domain
    assert expect in {str(a) for a in plan.goal}
    final = final_state(list(plan.actions), set(plan.state.atoms))
    assert set(plan.goal) <= final


def test_planning_cli_timeout_is_one_line_and_bounded(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    import time

    colours = ["red", "blue", "green", "yellow", "orange", "purple", "pink", "brown", "white", "black", "grey",
               "cyan", "magenta", "violet"]
    objs = []
    for i, c in enumerate(colours):  # 14 blocks dealt onto 4 stacks
        stack, level = i % 4, i // 4
        objs.append(_obj(f"b{i}", c, "block", (0.22, -0.18 + 0.12 * stack), 0.04 * level, BLOCK))
    scene = tmp_path / "stacks.json"
    scene.write_text(json.dumps({"image_size": {"width": 640, "height": 480}, "objects": objs}))
    goal = ", ".join(f"on({a}_block,{b}_block)" for a, b in zip(colours, colours[1:], strict=False))
    t0 = time.perf_counter()
    r = cli("plan", scene, "--goal", goal, "--planner", "tamer", "--timeout", "1", "-o", tmp_path / "p.json")
    assert time.perf_counter() - t0 < 5.0
    assert_one_line_error(r, "timed out", "tamer", "1 s")
    assert not (tmp_path / "p.json").exists()


def test_planning_cli_unwritable_output_is_one_line(cli, scene_file: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = cli("pddl", scene_file, "--goal", "in(red_block,red_tray)", "-o", blocker)
    assert_one_line_error(r, "cannot write the PDDL files", str(blocker))
    r = cli("plan", scene_file, "--goal", "in(red_block,red_tray)", "-o", blocker / "plan.json")
    assert_one_line_error(r, "cannot write", "plan.json")
