"""End-to-end ``plantorv solve`` on the default scene, split by step, and the share of start-up imports.

Peer: the bare interpreter start (``python -c pass``), run side by side, so the start-up cost that is
plantorv's own (imports before the command starts) is visible. Target: start-up ≤ 15 % of the run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import Row, timeit


def _solve(tmp: Path, k: int) -> tuple[float, dict, str]:  # type: ignore[type-arg]
    out = tmp / f"run{k}"
    t0 = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-m", "plantorv.cli", "solve", "put blocks in matching trays", "--out", str(out)],
        capture_output=True, text=True, timeout=900,
    )
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return wall, {}, (proc.stderr.strip().splitlines() or [""])[-1]
    return wall, json.loads((out / "run.json").read_text()), ""


def run(quick: bool = False) -> list[Row]:
    rows: list[Row] = []
    repeat = 1 if quick else 3
    with tempfile.TemporaryDirectory() as tmp:
        # One run first, as a user's first: on a fresh machine it writes the per-rig tables the later runs read.
        first, _, err = _solve(Path(tmp), 0)
        if err:
            return [Row("solve", "default scene", None, note=f"failed: {err}")]
        runs = [_solve(Path(tmp), k + 1) for k in range(repeat)]
    if any(err for _, _, err in runs):
        return [Row("solve", "default scene", None, note=f"failed: {next(e for _, _, e in runs if e)}")]
    runs.sort(key=lambda r: r[0])
    wall, data, _ = runs[len(runs) // 2]
    bare = timeit(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), repeat=3)
    startup = data.get("startup_s") or 0.0
    share = 100.0 * startup / wall if wall else 0.0
    steps = ", ".join(f"{k} {v:.2f}s ({100.0 * v / wall:.0f} %)" for k, v in data["timings_s"].items())
    rows.append(Row("solve", f"default scene, end to end (median of {repeat}, tables warm)", wall, "python -c pass", bare,
                    f"{data['outcome']}; target ≤ 5 s; start-up {startup:.2f} s = {share:.1f} % (target <= 15 %); "
                    f"the run before them {first:.2f} s"))
    rows.append(Row("solve", "time per step (share of the wall time)", sum(data["timings_s"].values()), note=steps))
    return rows
