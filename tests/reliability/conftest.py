"""Print the reliability figures as one table at the end of the session (not under xdist workers)."""

from __future__ import annotations

import os
from typing import Any

from tests.reliability.reliability_common import FIGURES


def pytest_runtest_logreport(report: Any) -> None:
    # Name every known bug (strict xfail) under the table, so the figures carry their own routing list.
    if report.when == "call" and getattr(report, "wasxfail", None) and report.skipped:
        FIGURES.note("known bugs (xfail)", f"{report.nodeid.split('::')[-1]}: {report.wasxfail[:150]}")


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: Any) -> None:
    if not FIGURES.rows or os.environ.get("PYTEST_XDIST_WORKER"):
        return
    terminalreporter.write_sep("=", "plantorv reliability figures")
    terminalreporter.write_line(FIGURES.table())
