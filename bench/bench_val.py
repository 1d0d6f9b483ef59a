"""VAL at its default tolerance on every plan plantorv reports "validated": tray sorting up to N = 100 and
towers, every engine offered, one to four arms.

Each plan is written as plantorv writes it (domain.pddl, problem.pddl, plan.pddl) and checked by VAL
(KCL-Planning's validator, ``../shared/tools/val``) with its default tolerance, 0.01 s: dependent happenings
must be at least that far apart. Skipped when VAL is not there. Tamer is capped (it slows down sharply from
~20 objects); a case an engine does not solve in time is counted apart, not as a VAL failure.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from bench.bench_planning import tower_task, tray_task
from bench.common import Row
from plantorv.errors import PlanningError
from tests.planning import val

GROUP = "VAL"


def _val(d: Path, p: Path, plan: Path) -> tuple[bool, str]:
    r = val.validate(d, p, plan, timeout_s=300)
    assert r is not None  # run() checks that VAL is there
    last = next((ln for ln in reversed(r.stdout.splitlines()) if ln.strip()), "")
    return r.returncode == 0, last


def run(quick: bool = False) -> list[Row]:
    if not val.available():
        return [Row(GROUP, "VAL on emitted plans", None, note="VAL not found at ../shared/tools/val; skipped")]
    from plantorv.planning import render
    from plantorv.planning.solve import plan_goal, prepare, write_pddl

    trays = [5, 20, 50] if quick else [5, 10, 20, 40, 50, 70, 100]
    towers = [3, 6] if quick else [3, 6, 9, 12]
    arm_counts = [1, 2] if quick else [1, 2, 3, 4]
    engines = {"lpg": 120.0, "lpg-quality": 120.0, "tamer": 20.0, "auto": 120.0}
    rows: list[Row] = []
    with tempfile.TemporaryDirectory(prefix="plantorv-bench-val-") as tmp:
        for engine, cap in engines.items():
            checked = valid = unsolved = 0
            failures: list[str] = []
            t0 = time.perf_counter()
            cases = [("tray", n, tray_task(n)) for n in trays] + [("tower", n, tower_task(n)) for n in towers]
            for kind, n, (state, goal) in cases:
                for arms in arm_counts:
                    if engine == "tamer" and n > 20:
                        continue
                    print(f"  VAL: {engine} {kind} N={n} arms={arms}", file=sys.stderr, flush=True)
                    d = Path(tmp) / f"{engine}-{kind}-{n}-{arms}"
                    try:
                        plan = plan_goal(state, goal, planner=engine, timeout_s=cap, arms=arms)
                    except PlanningError:
                        unsolved += 1
                        continue
                    _, dom, problem = prepare(state, goal, "auto", arms)
                    dp, pp = write_pddl(problem, dom, d)
                    (d / "plan.pddl").write_text(render.pddl_plan_text(plan))
                    ok, last = _val(dp, pp, d / "plan.pddl")
                    checked += 1
                    valid += ok
                    if not ok:
                        failures.append(f"{kind} N={n} arms={arms}: {last[:80]}")
            note = f"{valid}/{checked} valid at -t 0.01 (arms {arm_counts[0]}-{arm_counts[-1]}, tray N ≤ {trays[-1]}, towers ≤ {towers[-1]})"
            if unsolved:
                note += f"; {unsolved} not solved within {cap:g} s"
            if failures:
                note += "; first invalid: " + failures[0]
            rows.append(Row(GROUP, f"{engine}: every emitted plan", time.perf_counter() - t0, note=note))
    return rows
