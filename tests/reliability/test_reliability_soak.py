"""Soak: many ``plantorv solve`` runs in the simulator over seeded random scenes, some with injected grasp
failures. Every run must end cleanly — exit 0 with a verified goal, or exit 2 with the reason recorded
in run.json — never a crash (exit 1), a traceback, or a run folder without an outcome.

Only scenes the instruction applies to are used (a block and a tray of its colour). ``make reliability`` runs 200 (PLANTORV_RELIABILITY=1, or PLANTORV_SOAK_RUNS=N); ``make test`` runs one.
"""

from __future__ import annotations

import json
import os
import re
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
from reliability_common import FIGURES, SLOW, SLOW_REASON, run_cli

INSTRUCTION = "put blocks in matching trays"


def soak_run(root: Path, seed: int, inject: int) -> dict[str, Any]:
    out = root / f"run-{seed}-{inject}"
    argv: list[str | Path] = ["solve", INSTRUCTION, "--demo", f"sim:random:{seed}:1", "--scale", "1.0", "-o", out,
            "--timeout", "30"]
    if inject:
        argv += ["--inject-grasp-failures", str(inject)]
    o = run_cli(argv)
    record: dict[str, Any] = {}
    run_json = out / "run.json"
    if run_json.is_file():
        record = json.loads(run_json.read_text(encoding="utf-8"))
    attempts = record.get("attempts", [])
    return {
        "seed": seed, "inject": inject, "code": o.code, "traceback": "Traceback" in o.err,
        "outcome": record.get("outcome"), "reason": record.get("reason"),
        "replans": max(0, len(attempts) - 1), "robot_calls": len(o.robot_calls),
        "attempt_outcomes": [a.get("outcome") for a in attempts],
        "error": o.error_lines[-1] if o.error_lines else "",
    }


def clean_end(r: dict[str, Any]) -> list[str]:
    problems = []
    if r["code"] not in (0, 2):
        problems.append(f"exit {r['code']}: {r['error'][:160]}")
    if r["traceback"]:
        problems.append("traceback")
    if r["code"] == 0 and r["outcome"] in (None, "failed"):
        problems.append(f"exit 0 but outcome {r['outcome']!r}")
    if r["code"] == 2 and not (r["reason"] or r["error"]):
        problems.append("failed without a recorded reason")
    if r["code"] == 2 and r["outcome"] is not None and not r["reason"]:
        problems.append("run.json has no reason")
    if "running" in r["attempt_outcomes"]:
        problems.append(f"run.json still shows an attempt running: {r['attempt_outcomes']}")
    return problems


def instruction_applies(seed: int) -> bool:
    """The random scene has a block outside the tray of its colour (else the sentence asks nothing)."""
    from plantorv.sim.scenes import random_world

    w = random_world(seed, 1)
    trays = {o.color: o.id for o in w.placed if o.kind == "tray"}
    return any(o.kind == "block" and o.color in trays and o.support != trays[o.color] for o in w.placed)


def soak(root: Path, runs: int) -> list[dict[str, Any]]:
    results: list[dict[str, Any]] = []
    seed = 1000
    while len(results) < runs:
        seed += 1
        if instruction_applies(seed):
            results.append(soak_run(root, seed=seed, inject=1 if len(results) % 4 == 3 else 0))
    ok = sum(r["code"] == 0 for r in results)
    bad = [r for r in results if clean_end(r)]
    replans = Counter(r["replans"] for r in results)
    injected = [r for r in results if r["inject"]]
    FIGURES.add("soak/solve", cases=len(results), passed=len(results) - len(bad),
                crashes=sum(r["code"] not in (0, 2) for r in results),
                tracebacks=sum(r["traceback"] for r in results), verified=ok,
                replans=sum(r["replans"] for r in results))
    FIGURES.note("soak/solve", f"{ok}/{len(results)} verified ({100 * ok / max(1, len(results)):.0f} %); "
                 f"with injected grasp failure {sum(r['code'] == 0 for r in injected)}/{len(injected)}; "
                 f"replans per run {dict(sorted(replans.items()))}")
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        if r["code"] != 0:
            groups.setdefault(re.split(r"[:(]", r["reason"] or r["error"] or "?")[0].strip()[:60], []).append(r)
    for reason, rs in sorted(groups.items(), key=lambda kv: -len(kv[1]))[:6]:
        example = (rs[0]["reason"] or rs[0]["error"] or "")[:110]
        FIGURES.note("soak/solve", f"failed x{len(rs)}: {reason} (e.g. seed {rs[0]['seed']}: {example})")
    return results


def test_one_solve_run_with_a_grasp_failure_ends_cleanly(tmp_path: Path) -> None:
    seed = next(s for s in range(7, 100) if instruction_applies(s))
    r = soak_run(tmp_path, seed=seed, inject=1)
    FIGURES.add("soak/smoke", cases=1, passed=int(not clean_end(r)), crashes=int(r["code"] not in (0, 2)),
                tracebacks=int(r["traceback"]))
    assert not clean_end(r), (clean_end(r), r)


@pytest.mark.skipif(not SLOW and not os.environ.get("PLANTORV_SOAK_RUNS"), reason=SLOW_REASON)
def test_soak_many_solve_runs(tmp_path: Path) -> None:
    runs = int(os.environ.get("PLANTORV_SOAK_RUNS", "200"))
    results = soak(tmp_path, runs)
    bad = [(r["seed"], clean_end(r)) for r in results if clean_end(r)]
    assert not bad, bad[:10]


def test_a_run_that_fails_inside_an_attempt_records_how_the_attempt_ended(tmp_path: Path) -> None:
    from plantorv.cli.solve.runfolder import RunFolder, load_run

    run = RunFolder.create(tmp_path / "run", INSTRUCTION, {})
    run.new_attempt("initial")
    run.finish("failed", "no goal in the sentence")
    rec = load_run(tmp_path / "run")
    assert rec["outcome"] == "failed"
    assert rec["attempts"][-1]["outcome"] == "failed" and rec["attempts"][-1]["reason"] == "no goal in the sentence"
