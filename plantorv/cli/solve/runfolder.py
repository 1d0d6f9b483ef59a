"""The run folder: every artefact of a ``solve`` run, written atomically, plus ``run.json``.

Layout (attempt k ≥ 1 is one perceive → … → verify pass; replanning starts a new attempt)::

    RUN/run.json                provenance, config, per-step timings, outcome
    RUN/attempt_<k>/scene.json  overlay.png  facts.lp  goal.lp  domain.pddl  problem.pddl
                    plan.json   plan.pddl    gantt.png tree.txt tree.dot tree.xml
                    execution.log  verify.json  world_before.json (sim)  world_after.json (sim)
    RUN/scene.json, RUN/plan.json, ...   copies of the last attempt's files, for a quick look

``run.json`` is rewritten after every step, so a crash or an error leaves a record of how far it got.
"""

from __future__ import annotations

import json
import platform
import shutil
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from plantorv import __version__
from plantorv.errors import InputError, PlantorvError
from plantorv.io.atomic import write_bytes_atomic, write_text_atomic

RUN_SCHEMA = "plantorv.run/1"


def default_run_dir(root: str | Path = "runs") -> Path:
    stamp = datetime.now(UTC).strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"run-{stamp}"
    out, n = base, 1
    while out.exists():
        n += 1
        out = base.with_name(f"{base.name}-{n}")
    return out


def _clear_previous_run(root: Path) -> None:
    """A reused run folder must never mix two runs: a previous run's files go; other files stop the run."""
    entries = [p for p in root.iterdir() if not p.name.startswith(".")]
    if not entries:
        return
    if not (root / "run.json").is_file():
        raise InputError("the run folder is not empty and holds no earlier run (no run.json); "
                         "give a new or empty folder", source=root, field="--out")
    attempts = [p for p in entries if p.is_dir() and p.name.startswith("attempt_")]
    names = {"run.json"} | {f.name for d in attempts for f in d.iterdir() if f.is_file()}
    for d in attempts:
        shutil.rmtree(d)
    for p in entries:
        if p.is_file() and p.name in names:
            p.unlink()


def _versions() -> dict[str, str]:
    from importlib import metadata

    out = {"plantorv": __version__, "python": platform.python_version()}
    for dist in ("unified-planning", "up-tamer", "up-lpg", "py-trees", "clingo", "numpy", "opencv-python-headless",
                 "onnxruntime", "ur-rtde", "pydantic"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "missing"
    return out


@dataclass
class StepRecord:
    name: str
    attempt: int
    seconds: float = 0.0
    status: str = "running"  # running | ok | failed | skipped
    detail: str = ""


@dataclass
class RunFolder:
    root: Path
    instruction: str
    config: dict[str, Any]
    steps: list[StepRecord] = field(default_factory=list)
    attempts: list[dict[str, Any]] = field(default_factory=list)
    outcome: str = "running"
    reason: str | None = None
    started: str = field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    startup_s: float | None = None
    attempt: int = 0

    @classmethod
    def create(cls, root: Path, instruction: str, config: dict[str, Any]) -> RunFolder:
        if root.exists() and not root.is_dir():
            raise InputError("the run folder path exists and is not a folder", source=root, field="--out")
        try:
            root.mkdir(parents=True, exist_ok=True)
            _clear_previous_run(root)
            probe = root / ".write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            raise InputError(f"cannot write the run folder: {exc.strerror or exc}", source=root, field="--out") from exc
        run = cls(root=root, instruction=instruction, config=config)
        run.save()
        return run

    # -- attempts and files -------------------------------------------------------------------------
    def new_attempt(self, why: str) -> Path:
        self.attempt += 1
        self.attempts.append({"attempt": self.attempt, "why": why, "outcome": "running"})
        d = self.attempt_dir
        d.mkdir(parents=True, exist_ok=True)
        self.save()
        return d

    @property
    def attempt_dir(self) -> Path:
        return self.root / f"attempt_{self.attempt}"

    def path(self, name: str) -> Path:
        return self.attempt_dir / name

    def write_text(self, name: str, text: str) -> Path:
        return write_text_atomic(self.path(name), text)

    def write_bytes(self, name: str, data: bytes) -> Path:
        return write_bytes_atomic(self.path(name), data)

    def end_attempt(self, outcome: str, **info: Any) -> None:
        self.attempts[-1].update(outcome=outcome, **info)
        self.save()

    def publish_latest(self) -> None:
        """Copy the last attempt's artefacts to the run folder's top level."""
        for f in self.attempt_dir.iterdir():
            if f.is_file() and not f.name.startswith("."):
                shutil.copy2(f, self.root / f.name)

    # -- steps --------------------------------------------------------------------------------------
    @contextmanager
    def step(self, name: str) -> Iterator[StepRecord]:
        rec = StepRecord(name=name, attempt=self.attempt)
        self.steps.append(rec)
        t0 = time.perf_counter()
        try:
            yield rec
        except PlantorvError as exc:
            rec.status, rec.detail = "failed", exc.one_line()
            raise
        except BaseException as exc:
            rec.status, rec.detail = "failed", f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            raise
        else:
            if rec.status == "running":
                rec.status = "ok"
        finally:
            rec.seconds = round(time.perf_counter() - t0, 4)
            self.save()

    def finish(self, outcome: str, reason: str | None = None) -> None:
        self.outcome, self.reason = outcome, reason
        if self.attempts and self.attempts[-1]["outcome"] == "running":
            # An error ended the run inside an attempt: the record must not show it still running.
            self.attempts[-1].update(outcome=outcome, **({"reason": reason} if reason else {}))
        self.save()

    # -- run.json -----------------------------------------------------------------------------------
    def record(self) -> dict[str, Any]:
        totals: dict[str, float] = {}
        for s in self.steps:
            totals[s.name] = round(totals.get(s.name, 0.0) + s.seconds, 4)
        return {
            "schema": RUN_SCHEMA,
            "instruction": self.instruction,
            "started": self.started,
            "outcome": self.outcome,
            "reason": self.reason,
            "versions": _versions(),
            "config": self.config,
            "startup_s": self.startup_s,
            "timings_s": totals,
            "steps": [s.__dict__ for s in self.steps],
            "attempts": self.attempts,
        }

    def save(self) -> None:
        write_text_atomic(self.root / "run.json", json.dumps(self.record(), indent=2) + "\n")


def load_run(root: str | Path) -> dict[str, Any]:
    p = Path(root) / "run.json"
    if not p.is_file():
        raise InputError("not a run folder (no run.json); give a folder written by `plantorv solve --out`", source=root)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise InputError(f"run.json is not readable JSON: {exc}", source=p) from exc
    if not isinstance(data, dict) or data.get("schema") != RUN_SCHEMA:
        raise InputError(f"run.json is not a {RUN_SCHEMA} record", source=p)
    return data


def report_text(data: dict[str, Any]) -> str:
    lines = [
        f"instruction: {data.get('instruction')!r}",
        f"outcome:     {data.get('outcome')}" + (f" — {data['reason']}" if data.get("reason") else ""),
        f"started:     {data.get('started')}   plantorv {data.get('versions', {}).get('plantorv', '?')}",
    ]
    attempts = data.get("attempts", [])
    for i, a in enumerate(attempts):
        # Each attempt's reason is the next one's "why" and the last one's is the run's: said once.
        why = a.get("why")
        if i > 0 and why == attempts[i - 1].get("reason"):
            why = f"after attempt {attempts[i - 1].get('attempt')}"
        skip = {"attempt", "why", "outcome"} | ({"reason"} if i == len(attempts) - 1 and a.get("reason") == data.get("reason") else set())
        extra = ", ".join(f"{k}={v}" for k, v in a.items() if k not in skip)
        lines.append(f"attempt {a.get('attempt')}: {a.get('outcome')} ({why})" + (f"; {extra}" if extra else ""))
    timings = data.get("timings_s", {})
    if timings:
        total = sum(timings.values())
        lines.append("time per step: " + ", ".join(f"{k} {v:.2f} s" for k, v in timings.items()) + f" (total {total:.2f} s)")
    return "\n".join(lines)
