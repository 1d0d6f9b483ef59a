"""Shared fixtures: run the real CLI in-process and capture what it prints."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import pytest

from plantorv.cli.app import run


@dataclass
class CliResult:
    code: int
    out: str
    err: str

    @property
    def error_line(self) -> str:
        lines = [ln for ln in self.err.splitlines() if ln.strip()]
        return lines[-1] if lines else ""


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., CliResult]:
    def _run(*args: str) -> CliResult:
        capsys.readouterr()
        code = run([str(a) for a in args])
        captured = capsys.readouterr()
        return CliResult(code, captured.out, captured.err)

    return _run


def assert_one_line_error(result: CliResult, *needles: str) -> None:
    """Exit 2, exactly one line on stderr naming every needle, no traceback."""
    assert result.code == 2, (result.code, result.out, result.err)
    lines = [ln for ln in result.err.splitlines() if ln.strip()]
    assert len(lines) == 1, result.err
    assert "Traceback" not in result.err
    for n in needles:
        assert n in lines[0], (n, lines[0])


def assert_error_line(result: CliResult, *needles: str) -> None:
    """Exit 2 and exactly one ``plantorv: error:`` line naming every needle (progress lines may precede it)."""
    assert result.code == 2, (result.code, result.out, result.err)
    assert "Traceback" not in result.err
    errors = [ln for ln in result.err.splitlines() if ln.startswith("plantorv: error:")]
    assert len(errors) == 1, result.err
    assert result.err.rstrip().splitlines()[-1] == errors[0]
    for n in needles:
        assert n in errors[0], (n, errors[0])


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """``@pytest.mark.slow`` splits the long suites from ``make test``: they run only under
    ``make reliability`` (PLANTORV_RELIABILITY=1), or when the marker's ``also_with`` variable is set."""
    import os

    if os.environ.get("PLANTORV_RELIABILITY") == "1":
        return
    skip = pytest.mark.skip(reason="slow: only in `make reliability` (PLANTORV_RELIABILITY=1)")
    for item in items:
        mark = item.get_closest_marker("slow")
        if mark is not None and not os.environ.get(mark.kwargs.get("also_with", "")):
            item.add_marker(skip)


@pytest.fixture(autouse=True, scope="session")
def _table_cache(tmp_path_factory: pytest.TempPathFactory) -> None:
    """Per-rig tables go to a folder of the test session, not the user's ~/.cache (still exercised)."""
    import os

    from plantorv.io.tablecache import ENV

    os.environ.setdefault(ENV, str(tmp_path_factory.mktemp("tables")))
