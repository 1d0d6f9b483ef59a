"""VAL (KCL-Planning's plan validator, ``../shared/tools/val``) on written PDDL files, where the machine has it.

Not a test dependency: tests pass over it (or skip) when it is absent, the benchmarks report it as not
checked. Run at VAL's default tolerance (0.01 s between dependent happenings).
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

VAL_DIR = Path(__file__).resolve().parents[3] / "shared" / "tools" / "val"
EXE = VAL_DIR / "Validate"


def available() -> bool:
    return EXE.is_file() and os.access(EXE, os.X_OK)


def validate(domain: Path, problem: Path, plan: Path, timeout_s: float = 120.0) -> subprocess.CompletedProcess[str] | None:
    """VAL's run on the three files (exit 0: valid), or None when VAL is not on this machine."""
    if not available():
        return None
    return subprocess.run([str(EXE), str(domain), str(problem), str(plan)], capture_output=True, text=True,
                          env={**os.environ, "LD_LIBRARY_PATH": str(VAL_DIR)}, timeout=timeout_s)
