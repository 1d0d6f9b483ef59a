"""The user's own PDDL: `plantorv plan --domain D --problem P` on IPC-style problems (satellite, driverlog, rovers,
depots, blocksworld: tests/planning/ipc_style.py) against the engine run bare.

Ours: the whole command (read, ``either`` compiled, engine race in forked children, validation, ε-separation,
plan JSON and plan text written), one process per problem. Peer: a minimal unified-planning script with the
engine our run used (the same PDDL; for a domain with ``either`` types the compiled text, which the bare
reader needs). When ``../shared/tools/val`` is there, every plan we wrote is checked by VAL at its default
tolerance (0.01 s) against the user's own files.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench.bench_planning import MINIMAL, _timed
from bench.common import Row
from tests.planning import val

GROUP = "user pddl"


def _val(domain: Path, problem: Path, plan: Path) -> bool | None:
    r = val.validate(domain, problem, plan)
    return None if r is None else r.returncode == 0


def _case(d: Path, suite: str, size: int, repeat: int) -> tuple[float | None, float | None, str, bool | None]:
    from plantorv.planning.either import compile_either
    from tests.planning.ipc_style import SUITES

    dom, prob = SUITES[suite](size)
    dp, pp = d / f"{suite}-domain.pddl", d / f"{suite}-{size}.pddl"
    dp.write_text(dom)
    pp.write_text(prob)
    bare = d / f"{suite}-domain-bare.pddl"
    bare.write_text(compile_either(dom)[0])
    exe = str(Path(sys.executable).with_name("plantorv"))
    out, text = d / f"{suite}-{size}.json", d / f"{suite}-{size}.plan"
    cmd = [exe, "plan", "--domain", str(dp), "--problem", str(pp), "-o", str(out), "--pddl-plan", str(text),
           "--timeout", "120"]
    try:
        ours = [_timed(cmd)[0] for _ in range(repeat)]
    except subprocess.CalledProcessError as exc:
        return None, None, f"failed: {(exc.stderr or b'').decode()[-120:]}", None
    plan = json.loads(out.read_text())
    engine = plan["engine"]
    script = d / "minimal.py"
    script.write_text(MINIMAL)
    try:
        peer = [_timed([sys.executable, str(script), str(bare), str(pp), engine])[0] for _ in range(repeat)]
        peer_s: float | None = statistics.median(peer)
    except subprocess.CalledProcessError:
        peer_s = None
    span = f"{len(plan['actions'])} steps" if plan["classical"] else f"makespan {plan['makespan']:.1f}"
    return statistics.median(ours), peer_s, f"{engine}, {len(plan['actions'])} actions, {span}", _val(dp, pp, text)


def run(quick: bool = False) -> list[Row]:
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    sizes = {"satellite": [2, 8] if quick else [1, 5, 10, 15, 20], "driverlog": [2, 8] if quick else [1, 5, 10, 15, 20],
             "rovers": [2, 8] if quick else [1, 5, 10, 15, 20],
             "depots": [2, 8] if quick else [1, 5, 10, 15, 20], "blocksworld": [10, 30] if quick else [10, 20, 30, 40, 50]}
    repeat = 1 if quick else 3
    rows: list[Row] = []
    checked = valid = 0
    with tempfile.TemporaryDirectory(prefix="plantorv-bench-user-") as tmp:
        for suite, ns in sizes.items():
            for n in ns:
                print(f"  user pddl: {suite} size {n}", file=sys.stderr, flush=True)
                ours, peer, note, ok = _case(Path(tmp), suite, n, repeat)
                if ok is not None:
                    checked += 1
                    valid += ok
                    note += f"; VAL -t 0.01 {'valid' if ok else 'INVALID'}"
                rows.append(Row(GROUP, f"plan --domain --problem: {suite} size {n}", ours, "the engine bare (UP script)",
                                peer, f"{note}; median of {repeat}"))
    rows.append(Row(GROUP, "VAL at its default tolerance", None, note=f"{valid}/{checked} plans valid" if checked
                    else "VAL not found at ../shared/tools/val; not checked"))
    return rows
