"""Shared pieces of the reliability suites: run the real CLI in-process with a robot spy, judge the result.

The spy wraps the public command methods of :class:`plantorv.execution.robot.Robot` (every backend's
motion goes through them, by the safety layer's design), so a suite can tell whether a bad input ever
reached a robot. Figures go to :data:`FIGURES`, which ``conftest.py`` prints as one table.
"""

from __future__ import annotations

import contextlib
import io
import os
from collections import Counter, defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

SLOW = os.environ.get("PLANTORV_RELIABILITY") == "1"
SLOW_REASON = "slow reliability run: only in `make reliability` (PLANTORV_RELIABILITY=1)"


@dataclass
class Figures:
    """Counters per suite; ``table()`` renders them for the terminal summary."""

    rows: dict[str, Counter[str]] = field(default_factory=lambda: defaultdict(Counter))
    notes: dict[str, list[str]] = field(default_factory=lambda: defaultdict(list))

    def add(self, suite: str, **counts: int) -> None:
        self.rows[suite].update(counts)

    def note(self, suite: str, text: str) -> None:
        self.notes[suite].append(text)

    def table(self) -> str:
        cols = ("cases", "passed", "xfail", "crashes", "tracebacks", "unsafe", "leaks")
        lines = [f"{'suite':34s}" + "".join(f"{c:>11s}" for c in cols) + "  other"]
        total: Counter[str] = Counter()
        for suite in sorted(self.rows):
            row = self.rows[suite]
            total.update({c: row[c] for c in cols})
            other = ", ".join(f"{k}={v}" for k, v in sorted(row.items()) if k not in cols)
            lines.append(f"{suite:34s}" + "".join(f"{row[c]:>11d}" for c in cols) + f"  {other}")
        lines.append(f"{'TOTAL':34s}" + "".join(f"{total[c]:>11d}" for c in cols))
        for suite in sorted(self.notes):
            for text in self.notes[suite]:
                lines.append(f"  {suite}: {text}")
        return "\n".join(lines)


FIGURES = Figures()


@dataclass
class Outcome:
    code: int
    out: str
    err: str
    robot_calls: list[str]

    @property
    def error_lines(self) -> list[str]:
        return [ln for ln in self.err.splitlines() if ln.startswith("plantorv: error:")]


@contextlib.contextmanager
def robot_spy() -> Iterator[list[str]]:
    """Record every public robot command (move_l, gripper_move) any backend receives meanwhile."""
    from plantorv.execution.robot import Robot

    calls: list[str] = []
    orig_move, orig_grip = Robot.move_l, Robot.gripper_move

    def move_l(self: Robot, pose: Any, speed: float, accel: float) -> None:
        calls.append(f"{type(self).__name__}.move_l {pose}")
        orig_move(self, pose, speed, accel)

    def gripper_move(self: Robot, width_m: float, speed: float = 1.0, force: float = 0.5) -> None:
        calls.append(f"{type(self).__name__}.gripper_move {width_m}")
        orig_grip(self, width_m, speed, force)

    Robot.move_l, Robot.gripper_move = move_l, gripper_move  # type: ignore[method-assign]
    try:
        yield calls
    finally:
        Robot.move_l, Robot.gripper_move = orig_move, orig_grip  # type: ignore[method-assign]


def run_cli(argv: Sequence[str | Path], cwd: Path | None = None) -> Outcome:
    """The real CLI in-process, stdout/stderr captured, robot commands spied on."""
    from plantorv.cli.app import run

    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    os.environ.pop("PLANTORV_DEBUG", None)  # -vv in an earlier in-process run leaves it set
    try:
        if cwd is not None:
            os.chdir(cwd)
        with robot_spy() as calls, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = run([str(a) for a in argv])
    finally:
        os.chdir(old)
        os.environ.pop("PLANTORV_DEBUG", None)
    return Outcome(code, out.getvalue(), err.getvalue(), calls)


def judge_bad_input(o: Outcome, needle: str, outputs: Sequence[str]) -> list[str]:
    """Every way a bad-input run broke the contract (empty list: it failed cleanly)."""
    problems = []
    if "Traceback" in o.err or "Traceback" in o.out:
        problems.append("traceback printed")
    if o.code != 2:
        problems.append(f"exit {o.code} (want 2)")
    errs = o.error_lines
    if len(errs) != 1:
        problems.append(f"{len(errs)} error lines (want 1)")
    elif o.err.rstrip().splitlines()[-1] != errs[0]:
        problems.append("the error line is not the last line")
    elif needle not in errs[0]:
        problems.append(f"error line does not name {needle!r}")
    for p in outputs:
        if Path(p).exists():
            problems.append(f"partial output left: {Path(p).name}")
    if o.robot_calls:
        problems.append(f"{len(o.robot_calls)} robot command(s) sent")
    return problems


def summary_line(o: Outcome) -> str:
    lines = o.error_lines
    return lines[0][:200] if lines else (o.err.strip().splitlines() or ["<no stderr>"])[-1][:200]
