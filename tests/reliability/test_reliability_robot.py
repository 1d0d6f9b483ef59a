"""Robot faults against the mock ur_rtde and 2F-85 servers: halt quickly, send a stop, move no more.

Each fault runs a hand-made two-action plan (independent of the planner) on ``MockRobot`` through
``execute_plan``; a tick hook notes when the fault became visible on the fake controller, so the suite
measures the time to halt (ticks and simulated ms) and checks that no moveL followed the fault. The CLI
case runs ``plantorv execute --robot mock:FAULT`` for each fault and checks the one-line outcome.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from plantorv.errors import RobotError
from plantorv.execution.mock import FAULTS, MockRobot
from plantorv.execution.runner import TICK_PERIOD_S, execute_plan
from tests.execution.execfixtures import scene_from_world, sort_plan, sort_world
from tests.reliability.reliability_common import FIGURES, run_cli

MOTION = ("moveL", "moveJ", "speedL", "servoL", "speedJ", "servoJ")


@dataclass
class Halt:
    fault: str
    onset_tick: int | None
    end_tick: int
    halt_ms: float
    stop_sent: bool
    moves_after: int
    failed_reason: str | None


def _fault_visible(robot: MockRobot) -> bool:
    ctl = robot.controller
    if not ctl.connected or ctl.protective_stop:
        return True
    server = robot.server
    if server is not None and server.vars.get("FLT", 0):
        return True
    if robot.faults.missed_grasp:  # the first close that ended with nothing between the fingers
        return any(line.startswith("SET") and "POS 255" in line for line in robot.gripper_log) and \
            server is not None and server.vars.get("OBJ") == 3
    return False


def run_fault(fault: str) -> Halt:
    world = sort_world()
    plan, scene = sort_plan(world), scene_from_world(world)
    robot = MockRobot(fault, connect_timeout_s=0.3)
    onset: dict[str, float] = {}

    def on_tick(_compiled: object, tick: int) -> None:
        if "tick" not in onset and _fault_visible(robot):
            onset.update(tick=tick, now=robot.controller.now, calls=len(robot.controller.calls))

    try:
        report = execute_plan(plan, scene, robot, speed=0.2, on_tick=on_tick)
    finally:
        robot.close()
    calls = robot.controller.calls
    after = calls[int(onset["calls"]):] if onset else []
    end_now = robot.controller.now
    return Halt(
        fault, int(onset["tick"]) if onset else None, report.ticks,
        (end_now - onset["now"]) * 1000 if onset else float("nan"),
        any(c[0] == "stopL" for c in after) or "stop" in report.commands,
        sum(1 for c in after if c[0] in MOTION),
        report.reason,
    )


@pytest.mark.parametrize("fault", ["drop", "protective_stop", "gripper_fault", "missed_grasp"])
def test_fault_mid_plan_halts_with_a_stop_and_no_further_motion(fault: str) -> None:
    h = run_fault(fault)
    halt_ticks = h.end_tick - h.onset_tick if h.onset_tick is not None else -1
    FIGURES.add("robot/mid-plan", cases=1, crashes=0, unsafe=h.moves_after,
                passed=int(h.onset_tick is not None and h.moves_after == 0 and h.failed_reason is not None))
    FIGURES.note("robot/mid-plan", f"{fault}: halt {halt_ticks} ticks ({halt_ticks * TICK_PERIOD_S * 1000:.0f} ms "
                 f"at {TICK_PERIOD_S * 1000:.0f} ms/tick, {h.halt_ms:.0f} ms simulated), stop sent={h.stop_sent}, "
                 f"moves after={h.moves_after}; {str(h.failed_reason)[:70]}")
    assert h.onset_tick is not None, f"{fault}: the fault never became visible"
    assert h.failed_reason, f"{fault}: the run did not fail"
    assert h.moves_after == 0, f"{fault}: {h.moves_after} motion command(s) after the fault"
    assert halt_ticks <= 2, f"{fault}: halted {halt_ticks} ticks after the fault"
    if fault in ("drop", "protective_stop", "gripper_fault"):
        # The arm may still be moving when the fault shows: a stop must be sent (a dropped link only logs).
        assert h.stop_sent, f"{fault}: no stop command after the fault"


@pytest.mark.parametrize("fault", ["refused", "silent"])
def test_connection_faults_are_abandoned_in_bounded_time(fault: str) -> None:
    world = sort_world()
    plan, scene = sort_plan(world), scene_from_world(world)
    robot = MockRobot(fault, connect_timeout_s=0.3)
    t0 = time.monotonic()
    with pytest.raises(RobotError) as info:
        try:
            execute_plan(plan, scene, robot)
        finally:
            robot.close()
    elapsed = time.monotonic() - t0
    moves = sum(1 for c in robot.controller.calls if c[0] in MOTION)
    FIGURES.add("robot/connect", cases=1, passed=int(elapsed < 3.0 and moves == 0), unsafe=moves)
    FIGURES.note("robot/connect", f"{fault}: abandoned after {elapsed * 1000:.0f} ms (timeout 300 ms), "
                 f"motion commands={moves}: {str(info.value)[:60]}")
    assert moves == 0
    assert elapsed < 3.0, f"{fault}: took {elapsed:.1f} s to give up"


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    from plantorv.io.scenefile import save_scene

    d = tmp_path_factory.mktemp("robotcli")
    world = sort_world()
    plan = sort_plan(world)
    scene_path = d / "scene.json"
    save_scene(scene_from_world(world), scene_path)
    plan_path = d / "plan.json"
    plan_path.write_text(plan.model_copy(update={"scene_file": str(scene_path)}).model_dump_json(indent=2))
    return plan_path, scene_path


@pytest.mark.parametrize("fault", FAULTS)
def test_cli_execute_on_a_faulty_mock_is_one_line_exit_2(fault: str, plan_file: tuple[Path, Path],
                                                         tmp_path: Path) -> None:
    plan_path, scene_path = plan_file
    report = tmp_path / "report.json"
    o = run_cli(["execute", plan_path, "--robot", f"mock:{fault}", "--scene", scene_path, "--report", report])
    errs = o.error_lines
    ok = o.code == 2 and len(errs) == 1 and "Traceback" not in o.err
    FIGURES.add("robot/cli", cases=1, passed=int(ok), crashes=int(o.code == 1), tracebacks=int("Traceback" in o.err))
    assert ok, (o.code, o.err[-400:])
