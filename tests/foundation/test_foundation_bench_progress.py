"""`make bench` says what it is doing: a line per benchmark module with the time so far and an estimate of
what is left (issue #15: it printed nothing for ten minutes)."""

from __future__ import annotations

import sys
import types
from typing import Any

import pytest


def test_bench_prints_a_line_per_module_with_an_estimate(monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    import bench.__main__ as bench_main

    monkeypatch.setattr(sys, "argv", ["bench", "--quick"])
    infos = [types.SimpleNamespace(name=n) for n in ("bench_b", "common", "bench_a", "bench_c")]
    monkeypatch.setattr(bench_main.pkgutil, "iter_modules", lambda _paths: infos)
    ran: list[str] = []

    def fake_import(name: str) -> Any:
        return types.SimpleNamespace(run=lambda quick: ran.append(name) or [])

    monkeypatch.setattr(bench_main.importlib, "import_module", fake_import)
    assert bench_main.main() == 0
    err = capsys.readouterr().err
    assert ran == ["bench.bench_a", "bench.bench_b", "bench.bench_c"]
    lines = [ln for ln in err.splitlines() if ln.startswith("bench [")]
    assert [ln.split(" ...")[0] for ln in lines] == ["bench [1/3] bench_a", "bench [2/3] bench_b", "bench [3/3] bench_c"]
    assert "so far" in lines[0] and "left" in lines[1] and "left" not in lines[0]
