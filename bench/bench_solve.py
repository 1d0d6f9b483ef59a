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


def run(quick: bool = False) -> list[Row]:
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        t0 = time.perf_counter()
        proc = subprocess.run(
            [sys.executable, "-m", "plantorv.cli", "solve", "put blocks in matching trays", "--out", str(out)],
            capture_output=True, text=True, timeout=900,
        )
        wall = time.perf_counter() - t0
        if proc.returncode != 0:
            return [Row("solve", "default scene", None, note=f"failed: {proc.stderr.strip().splitlines()[-1:]}")]
        data = json.loads((out / "run.json").read_text())
    bare = timeit(lambda: subprocess.run([sys.executable, "-c", "pass"], check=True), repeat=3)
    startup = data.get("startup_s") or 0.0
    share = 100.0 * startup / wall if wall else 0.0
    steps = ", ".join(f"{k} {v:.2f}s" for k, v in data["timings_s"].items())
    rows.append(Row("solve", "default scene, end to end", wall, "python -c pass", bare,
                    f"{data['outcome']}; start-up {startup:.2f} s = {share:.1f} % (target <= 15 %)"))
    rows.append(Row("solve", "time per step", sum(data["timings_s"].values()), note=steps))
    return rows
