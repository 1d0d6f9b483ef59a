"""Soak: many ``plantorv solve`` runs in the simulator over seeded random scenes, some with injected grasp
failures. Every run must end cleanly — exit 0 with a verified goal, or exit 2 with the reason recorded
in run.json — never a crash (exit 1), a traceback, or a run folder without an outcome.

The varied soak (issue #14) takes turns over four task kinds (:mod:`soak_tasks`: matching trays, one
colour to a tray, stack one block on another, a tower of three) in paraphrased sentences, each on a
random world it asks something of, with a grasp slip injected in one run of four (on each kind in turn); it prints the
verified share per kind, the up-front refusals and every failure reason. ``make reliability`` runs 200
(PLANTORV_RELIABILITY=1, or PLANTORV_SOAK_RUNS=N); ``make test`` runs one.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

import pytest

from tests.reliability.reliability_common import FIGURES, run_cli
from tests.reliability.soak_tasks import KINDS, Task, varied_tasks

INSTRUCTION = "put blocks in matching trays"


def soak_run(root: Path, seed: int, inject: int, instruction: str = INSTRUCTION) -> dict[str, Any]:
    out = root / f"run-{seed}-{inject}"
    argv: list[str | Path] = ["solve", instruction, "--demo", f"sim:random:{seed}:1", "--scale", "1.0", "-o", out,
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
        "world": _last_world(out),
    }


def _last_world(out: Path) -> str:
    """The simulator's world at the end of the run: the run's world_after.json, else the last attempt's that
    acted (a final attempt that found the goal already held acts on nothing and writes none), else the start."""
    attempts = sorted(out.glob("attempt_*/world_after.json"), key=lambda f: int(f.parent.name.split("_")[1]))
    for f in (out / "world_after.json", *reversed(attempts), out / "world_before.json"):
        if f.is_file():
            return str(f)
    return ""


def truly_done(r: dict[str, Any], task: Any) -> bool | None:
    """Whether the task holds in the simulator's own world after the run (None: no world was written)."""
    from plantorv.sim.world import World
    from tests.reliability.soak_tasks import holds_in

    return holds_in(World.load(Path(r["world"])), task) if r["world"] else None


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


def _reason_class(r: dict[str, Any]) -> str:
    return re.split(r"[:(]", r["reason"] or r["error"] or "?")[0].strip()[:60]


def soak(root: Path, runs: int) -> list[dict[str, Any]]:
    results: list[dict[str, Any]] = []
    for i, (seed, task) in enumerate(varied_tasks(runs)):
        inject = 1 if i % 4 == (i // 4) % 4 else 0  # one run in four, the task kind it falls on rotating
        print(f"soak {i + 1}/{runs}: seed {seed}, {task.kind}: {task.sentence!r}", flush=True)
        r = soak_run(root, seed=seed, inject=inject, instruction=task.sentence)
        r.update(kind=task.kind, sentence=task.sentence, refused=r["code"] == 2 and r["robot_calls"] == 0,
                 true=truly_done(r, task))
        results.append(r)
    ok = sum(r["code"] == 0 for r in results)
    # The robot's verdict comes from its own photo; the simulator knows better.
    false_ok = [r for r in results if r["code"] == 0 and r["true"] is False]
    bad = [r for r in results if clean_end(r)]
    injected = [r for r in results if r["inject"]]
    lost = [r for r in results if "lost sight" in (r["reason"] or "")]
    FIGURES.add("soak/solve", cases=len(results), passed=len(results) - len(bad),
                crashes=sum(r["code"] not in (0, 2) for r in results),
                tracebacks=sum(r["traceback"] for r in results), verified=ok,
                replans=sum(r["replans"] for r in results))
    FIGURES.note("soak/solve", f"{ok}/{len(results)} verified ({100 * ok / max(1, len(results)):.0f} %); "
                 f"refused up front {sum(r['refused'] for r in results)}; "
                 f"with injected grasp slip {sum(r['code'] == 0 for r in injected)}/{len(injected)}; "
                 f"'lost sight' {len(lost)}; verified but not so in the simulator's world {len(false_ok)}"
                 + "".join(f"; e.g. seed {r['seed']} {r['sentence']!r}" for r in false_ok[:3]))
    for kind in KINDS:
        rs = [r for r in results if r["kind"] == kind]
        n_ok = sum(r["code"] == 0 for r in rs)
        FIGURES.note("soak/solve", f"{kind}: {n_ok}/{len(rs)} verified, {sum(r['refused'] for r in rs)} refused up front")
    groups: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        if r["code"] != 0:
            groups.setdefault(("refused: " if r["refused"] else "failed: ") + _reason_class(r), []).append(r)
    for reason, rs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        example = (rs[0]["reason"] or rs[0]["error"] or "")[:110]
        FIGURES.note("soak/solve", f"x{len(rs)} {reason} (e.g. seed {rs[0]['seed']} {rs[0]['sentence']!r}: {example})")
    return results


def test_one_solve_run_with_a_grasp_failure_ends_cleanly(tmp_path: Path) -> None:
    seed = next(s for s in range(7, 100) if instruction_applies(s))
    r = soak_run(tmp_path, seed=seed, inject=1)
    FIGURES.add("soak/smoke", cases=1, passed=int(not clean_end(r)), crashes=int(r["code"] not in (0, 2)),
                tracebacks=int(r["traceback"]))
    assert not clean_end(r), (clean_end(r), r)
    if r["code"] == 0:  # verified by its own photo: and so in the simulator's world
        assert truly_done(r, Task("matching", INSTRUCTION)) is True


def test_every_soak_task_asks_what_its_world_does_not_hold_yet() -> None:
    from plantorv.sim.scenes import random_world
    from tests.reliability.soak_tasks import holds_in

    tasks = varied_tasks(24, first_seed=40000)
    assert {t.kind for _, t in tasks} == set(KINDS)
    assert not any(holds_in(random_world(seed, 1), t) for seed, t in tasks if t.kind != "tower")


@pytest.mark.slow(also_with="PLANTORV_SOAK_RUNS")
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


def test_every_soak_sentence_reads_as_its_kind_on_the_worlds_ground_truth() -> None:
    """The soak's paraphrases parse (grammar, no LLM) to atoms of their kind on the ground-truth scene."""
    from plantorv.knowledge.facts import build_state
    from plantorv.knowledge.goals import parse_instruction
    from plantorv.sim.scene import load_scene_or_sim

    want = {"matching": {"in"}, "colour-to-tray": {"in"}, "stack": {"on"}, "tower": {"on"}}
    for seed, task in varied_tasks(24):
        state = build_state(load_scene_or_sim(f"sim:random:{seed}:1"))
        goal = parse_instruction(task.sentence, state)
        on = [a for a in goal.atoms if a.predicate == "on"]
        rest = {a.predicate for a in goal.atoms} - {"on"} if task.kind == "tower" else set()
        assert {a.predicate for a in goal.atoms} - rest == want[task.kind], (seed, task, goal.atoms)
        if task.kind == "tower":  # two on/2; its bottom on the table when it stands on another block
            assert len(on) == 2 and rest <= {"on_table"}, (seed, task, goal.atoms)


def test_the_truth_is_read_from_the_last_world_that_was_acted_on(tmp_path: Path) -> None:
    """A run whose last attempt only verified (the goal held already) has no world_after.json of its own:
    the soak judges it on the last attempt that acted, not as "no world"."""
    out = tmp_path / "run"
    for i in (1, 2, 10):
        (out / f"attempt_{i}").mkdir(parents=True)
    (out / "world_before.json").write_text("{}")
    assert _last_world(out) == str(out / "world_before.json")
    for i in (1, 2, 10):
        (out / f"attempt_{i}" / "world_after.json").write_text("{}")
    assert _last_world(out) == str(out / "attempt_10" / "world_after.json")  # by number, not by name
    (out / "world_after.json").write_text("{}")
    assert _last_world(out) == str(out / "world_after.json")
