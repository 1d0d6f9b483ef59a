"""An engine counts as available only if its module really imports (issue #15: up-lpg on Python 3.12
without pkg_resources was listed "ok" while unified-planning silently dropped it)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from plantorv.errors import PlanningError
from plantorv.planning import engines
from plantorv.planning.backends import EnginePlanner


@pytest.fixture
def broken_engine(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    (tmp_path / "up_broken_engine.py").write_text("import pkg_resources_that_is_gone\n", encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(engines.ENGINE_PACKAGES, "broken", ("up_broken_engine", "up-broken-engine"))
    monkeypatch.setattr(engines, "_LOAD_ERRORS", {})
    yield "broken"
    sys.modules.pop("up_broken_engine", None)


def test_an_engine_that_fails_to_import_is_not_available(broken_engine: str) -> None:
    why = engines.load_error(broken_engine)
    assert why is not None and "fails to import" in why and "pkg_resources_that_is_gone" in why
    assert not engines.installed(broken_engine)

    class Broken(EnginePlanner):
        engine = broken_engine

    assert "fails to import" in (Broken.check_available() or "")
    with pytest.raises(PlanningError, match="planning engine broken is installed but fails to import"):
        engines.require(broken_engine)


def test_an_absent_engine_names_its_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(engines.ENGINE_PACKAGES, "absent", ("up_no_such_engine_here", "up-no-such"))
    monkeypatch.setattr(engines, "_LOAD_ERRORS", {})
    assert engines.load_error("absent") == "not installed; install with `pip install up-no-such`"


def test_the_shipped_engines_load() -> None:
    assert engines.load_error("lpg") is None and engines.load_error("tamer") is None


def test_a_planner_registered_at_run_time_is_made_and_checked_like_the_shipped_ones(
        monkeypatch: pytest.MonkeyPatch) -> None:
    from plantorv import registry
    from plantorv.errors import BackendUnavailableError, UnknownBackendError
    from plantorv.planning.backends import check_planner, make_planner

    monkeypatch.setitem(registry._EXTRA, ("planner", "mine"), registry.BackendSpec(
        "planner", "mine", __name__, "_MinePlanner", "a test planner"))
    p = make_planner("mine", timeout_s=5.0, domain="stacking")
    assert isinstance(p, _MinePlanner) and p.timeout_s == 5.0 and p.domain == "stacking"
    with pytest.raises(BackendUnavailableError, match="planner 'mine' cannot run: no licence server"):
        check_planner("mine")
    with pytest.raises(UnknownBackendError, match="unknown planner backend 'nope'"):
        check_planner("nope")
    check_planner("auto")


class _MinePlanner(EnginePlanner):
    engine = "mine"

    @classmethod
    def check_available(cls) -> str | None:
        return "no licence server"
