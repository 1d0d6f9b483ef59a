"""Shared bench helpers: timing and the result row."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Row:
    group: str  # e.g. "perception"
    case: str  # what was measured
    ours_s: float | None  # plantorv's time (median), seconds
    peer: str = ""  # the named peer run side by side
    peer_s: float | None = None
    note: str = ""  # recall, memory, target, ...

    @property
    def ratio(self) -> float | None:
        if self.ours_s is None or not self.peer_s:
            return None
        return self.ours_s / self.peer_s


def timeit(fn: Callable[[], object], repeat: int = 5, warmup: int = 1) -> float:
    """Median wall time of ``fn`` over ``repeat`` runs, after ``warmup`` runs."""
    for _ in range(warmup):
        fn()
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)
