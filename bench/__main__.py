"""Run every benchmark module and print one table: ``python -m bench [--quick] [--only NAME]``."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import time
import traceback
from pathlib import Path

from bench.common import Row


def _fmt(x: float | None) -> str:
    if x is None:
        return "-"
    return f"{x * 1000:.1f} ms" if x < 1 else f"{x:.2f} s"


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"


def main() -> int:
    ap = argparse.ArgumentParser(prog="bench")
    ap.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    ap.add_argument("--only", default=None, help="run only bench_<ONLY>")
    ap.add_argument("--real-frames", default=None, help="labelled real-frames folder (index.json) for bench_realframes")
    args = ap.parse_args()
    if args.real_frames:
        import os

        os.environ["PLANTORV_REAL_FRAMES"] = args.real_frames
    here = Path(__file__).parent
    rows: list[Row] = []
    failed = 0
    todo = [m.name for m in sorted(pkgutil.iter_modules([str(here)]), key=lambda m: m.name)
            if m.name.startswith("bench_") and (not args.only or m.name == f"bench_{args.only}")]
    t_start = time.perf_counter()
    for k, name in enumerate(todo):
        elapsed = time.perf_counter() - t_start
        # Remaining time from the mean so far: rough (the modules differ), but never silent.
        eta = f", about {_minutes(elapsed / k * (len(todo) - k))} left" if k else ""
        print(f"bench [{k + 1}/{len(todo)}] {name} ... ({_minutes(elapsed)} so far{eta})", file=sys.stderr, flush=True)
        try:
            mod = importlib.import_module(f"bench.{name}")
            rows.extend(mod.run(quick=args.quick))
        except Exception:  # a broken benchmark must not hide the others
            failed += 1
            print(f"benchmark {name} failed:", file=sys.stderr)
            traceback.print_exc()
    from rich.console import Console
    from rich.table import Table

    table = Table(title="plantorv benchmarks")
    for col in ("group", "case", "plantorv", "peer", "peer time", "ratio", "note"):
        table.add_column(col, overflow="fold")
    for r in rows:
        ratio = f"{r.ratio:.3f}x" if r.ratio is not None else "-"
        table.add_row(r.group, r.case, _fmt(r.ours_s), r.peer, _fmt(r.peer_s), ratio, r.note)
    Console(width=180).print(table)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
