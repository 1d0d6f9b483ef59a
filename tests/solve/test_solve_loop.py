"""`plantorv solve` end to end on the synthetic scenes: the closed loop, the run folder, replanning, and that
no robot command is issued when an earlier step fails."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import pytest

from plantorv.cli.cmd_solve import DEMO_TASKS
from tests.conftest import CliResult, assert_error_line

RUN_FILES = ("scene.json", "overlay.png", "facts.lp", "goal.lp", "domain.pddl", "problem.pddl", "plan.json",
             "plan.pddl", "gantt.png", "tree.txt", "tree.dot", "tree.xml", "execution.log", "verify.json", "run.json")


def _run_json(run: Path) -> dict:
    return json.loads((run / "run.json").read_text())


@pytest.fixture(scope="module")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, Path]:
    from plantorv.cli.app import run

    out = tmp_path_factory.mktemp("solve") / "run"
    code = run(["solve", "put blocks in matching trays", "--out", str(out)])
    return code, out


def test_default_task_reaches_a_verified_goal(default_run: tuple[int, Path]) -> None:
    code, out = default_run
    data = _run_json(out)
    assert code == 0, data.get("reason")
    assert data["outcome"] == "verified"
    verify = json.loads((out / "verify.json").read_text())
    assert verify["all_hold"] and len(verify["atoms"]) >= 4


def test_run_folder_holds_every_artefact(default_run: tuple[int, Path]) -> None:
    _code, out = default_run
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    data = _run_json(out)
    for step in ("perceive", "facts", "goal", "pddl", "plan", "tree", "execute", "verify"):
        assert step in data["timings_s"], step
    assert data["versions"]["plantorv"] and data["config"]["robot"]["backend"] == "sim"
    plan = json.loads((out / "attempt_1" / "plan.json").read_text())
    assert plan["validated"] and plan["actions"]
    assert "move" in (out / "plan.pddl").read_text() or "(" in (out / "plan.pddl").read_text()


def test_report_prints_the_summary(default_run: tuple[int, Path], cli: Callable[..., CliResult]) -> None:
    _code, out = default_run
    r = cli("report", str(out))
    assert r.code == 0 and "verified" in r.out and "time per step" in r.out


@pytest.mark.parametrize("demo", ["sort-trays", "tower", "colors"])
@pytest.mark.parametrize("slips", [0, 1])
def test_paper_demos_verify_with_and_without_a_grasp_failure(
    demo: str, slips: int, tmp_path: Path, cli: Callable[..., CliResult]
) -> None:
    out = tmp_path / "run"
    r = cli("solve", DEMO_TASKS[demo], "--demo", demo, "--out", str(out), "--inject-grasp-failures", str(slips))
    data = _run_json(out)
    assert r.code == 0, (data["reason"], r.err)
    assert data["outcome"] == "verified"
    if slips:
        # the slipped grasp failed an action, and replanning from the re-perceived scene recovered
        assert len(data["attempts"]) >= 2
        assert "action failed" in data["attempts"][1]["why"]


def test_no_robot_command_when_planning_fails(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    out = tmp_path / "run"
    # The trays scene has no yellow tray: the goal cannot even be stated, so nothing may move.
    r = cli("solve", "put the red block in the yellow tray", "--out", str(out))
    assert_error_line(r, "yellow tray")
    data = _run_json(out)
    assert data["outcome"] == "failed"
    steps = [s["name"] for s in data["steps"]]
    assert "execute" not in steps and "goal" in steps
    assert not (out / "attempt_1" / "execution.log").exists()


def test_planner_timeout_is_reported_before_any_motion(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    out = tmp_path / "run"
    r = cli("solve", "put blocks in matching trays", "--out", str(out), "--timeout", "0.0001")
    assert r.code == 2 and "Traceback" not in r.err
    data = _run_json(out)
    assert "execute" not in [s["name"] for s in data["steps"]]
    assert any(s["name"] == "plan" and s["status"] == "failed" for s in data["steps"])


def test_mock_robot_runs_the_same_plan_but_cannot_verify(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    out = tmp_path / "run"
    r = cli("solve", "put the green block in the green tray", "--robot", "mock", "--out", str(out))
    data = _run_json(out)
    assert r.code == 0, data["reason"]
    assert data["outcome"] == "unverified"
    log = (out / "execution.log").read_text()
    assert "moveL" in log and "succeeded" in log


def test_mock_robot_fault_stops_and_reports(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    out = tmp_path / "run"
    r = cli("solve", "put the green block in the green tray", "--robot", "mock:protective_stop", "--out", str(out))
    assert_error_line(r, "task not achieved")
    assert _run_json(out)["outcome"] == "failed"
    assert "stop" in (out / "attempt_1" / "execution.log").read_text().lower()


def test_real_robot_defaults_to_a_dry_run(tmp_path: Path, cli: Callable[..., CliResult]) -> None:
    out = tmp_path / "run"
    # 127.0.0.1 on a port nobody listens on: a dry run must not even try to connect.
    r = cli("solve", "put the green block in the green tray", "--robot", "ur3://127.0.0.1", "--out", str(out))
    assert r.code == 0, r.err
    data = _run_json(out)
    assert data["outcome"] == "dry-run"
    assert "nothing was sent" in (out / "execution.log").read_text()
    assert "execute" not in [s["name"] for s in data["steps"]]


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["solve", "", "--out", "{tmp}/r"], ("instruction is empty",)),
        (["solve", "put blocks in matching trays", "--rgb", "x.png", "--out", "{tmp}/r"], ("--rgb, --depth and --rig",)),
        (["solve", "put blocks in matching trays", "--config", "{tmp}/none.toml"], ("none.toml", "not found")),
        (["solve", "put blocks in matching trays", "--demo", "nope", "--out", "{tmp}/r"], ("nope",)),
        (["solve", "put blocks in matching trays", "--max-replans", "-1"], ("--max-replans",)),
        (["report", "{tmp}"], ("not a run folder",)),
        (["demo", "juggling"], ("unknown demo", "juggling")),
    ],
)
def test_bad_input_is_one_line(args: list[str], needles: tuple[str, ...], tmp_path: Path,
                               cli: Callable[..., CliResult]) -> None:
    assert_error_line(cli(*[a.replace("{tmp}", str(tmp_path)) for a in args]), *needles)
