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
