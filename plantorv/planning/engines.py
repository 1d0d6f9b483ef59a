"""Run unified-planning engines under a hard wall-clock bound, one forked child process per engine.

Tamer ignores ``solve(timeout=)`` and LPG runs a native binary, so the only bound that always holds is a
process we can kill: each engine solves in a forked child that is the leader of its own process group,
and on timeout the whole group (the child and any planner binary it started) gets SIGKILL. Engines and
``unified_planning.engines`` are imported in the parent *before* forking, so the cost is paid once and
children racing in parallel start solving at once. The child sends back plain data (action names,
object names, start, duration) and the parent rebuilds the plan against its own problem and validates it.

LPG-td 1.4 prints temporal plan lines as ``0.0002: (MOVE A B) [5.0000])`` and up-lpg 0.1.3 rejects the
trailing ``)``; :func:`_patch_lpg` rewrites ``])`` to ``]`` in the plan file before up-lpg parses it, and
makes LPG's exit status say what happened (:func:`_lpg_status`). An engine that errors is not an answer:
the race goes on with the other engines (see :func:`race`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import multiprocessing as mp
import os
import signal
import sys
import time
import types
import warnings
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

from plantorv.errors import PlanningError
from plantorv.logs import get_logger

log = get_logger("planning")

# engine name → (python module, pip package). Only these are ever imported.
ENGINE_PACKAGES: dict[str, tuple[str, str]] = {
    "lpg": ("up_lpg", "up-lpg"),
    "lpg-quality": ("up_lpg", "up-lpg"),  # LPG's -quality mode: slower, much shorter plans (towers: ~2x)
    "tamer": ("up_tamer", "up-tamer"),
    "aries": ("up_aries", "up-aries"),
}
# Portfolio order: LPG is fastest from ~20 objects on, Tamer on tiny problems (and it completes the
# search when LPG gives up). See plantorv.planning.solve.portfolio for the staggering.
PORTFOLIO = ("lpg", "tamer", "aries")

LPG_SEED = 1  # LPG's local search is randomised; a fixed seed makes plans reproducible
RawAction = tuple[str, str, tuple[str, ...], str]  # start, action name, object names, duration


@dataclass
class EngineOutcome:
    engine: str
    status: str  # solved | unsolvable | unsolvable-proven | timeout | error
    actions: list[RawAction] = field(default_factory=list)
    seconds: float = 0.0
    message: str = ""


_LOAD_ERRORS: dict[str, str | None] = {}


def load_error(engine: str) -> str | None:
    """Why the engine's module cannot be used (None: it imports). Found on a package that is installed
    but does not import: up-lpg needs ``pkg_resources``, which setuptools 81 and later no longer ship and
    a fresh Python 3.12 venv lacks; unified-planning's factory then drops the engine without a word."""
    module, package = ENGINE_PACKAGES[engine]
    if module not in _LOAD_ERRORS:
        if importlib.util.find_spec(module) is None:
            _LOAD_ERRORS[module] = f"not installed; install with `pip install {package}`"
        else:
            try:
                with warnings.catch_warnings():  # pkg_resources' deprecation, on every run
                    warnings.filterwarnings("ignore", message="pkg_resources is deprecated", category=UserWarning)
                    importlib.import_module(f"{module}.lpg_planner" if module == "up_lpg" else module)
                _LOAD_ERRORS[module] = None
            except Exception as exc:  # noqa: BLE001 - any import failure makes the engine unusable
                hint = " 'setuptools<81'" if "pkg_resources" in str(exc) else f" --force-reinstall {package}"
                _LOAD_ERRORS[module] = (f"installed but fails to import ({type(exc).__name__}: {exc}); "
                                        f"repair with `pip install{hint}`")
    return _LOAD_ERRORS[module]


def installed(engine: str) -> bool:
    return load_error(engine) is None


def install_hint(engine: str) -> str:
    return f"pip install {ENGINE_PACKAGES[engine][1]}"


def require(engine: str) -> None:
    if engine not in ENGINE_PACKAGES:
        raise PlanningError(f"unknown planning engine {engine!r}; choose auto or one of: {', '.join(ENGINE_PACKAGES)}")
    why = load_error(engine)
    if why is not None:
        raise PlanningError(f"planning engine {engine} is {why}")


_LPG_PATCHED = False


def _patch_lpg() -> None:
    global _LPG_PATCHED
    if _LPG_PATCHED:
        return
    from up_lpg.lpg_planner import LPGEngine

    original = LPGEngine._plan_from_file

    def fixed(self: Any, problem: Any, plan_filename: str, get_item_named: Any) -> Any:
        with open(plan_filename, encoding="utf-8") as fh:
            text = fh.read()
        if "])" in text:
            with open(plan_filename, "w", encoding="utf-8") as fh:
                fh.write(text.replace("])", "]"))
        return original(self, problem, plan_filename, get_item_named)

    LPGEngine._plan_from_file = fixed
    LPGEngine._result_status = _lpg_status(LPGEngine._result_status)
    _LPG_PATCHED = True


LPG_UNREACHABLE = "Goals of the planning problem can not be reached"


def _lpg_status(original: Any) -> Any:
    """up-lpg calls every non-zero exit an INTERNAL_ERROR and keeps only LPG's output as the reason.

    LPG's own "goals can not be reached" (exit 1) is an incomplete unsolvability verdict, and a crash
    (LPG-td 1.4 segfaults in "Computing mutex..." when a goal fact is a fluent that no action can
    reach) is named as one, with the last line LPG printed, as the first log message.
    """

    def status(self: Any, problem: Any, plan: Any, retval: int = 0, log_messages: Any = None) -> Any:
        from unified_planning.engines import PlanGenerationResultStatus as S
        from unified_planning.engines.results import LogLevel, LogMessage

        out = "".join(m.message for m in log_messages or [] if m.level == LogLevel.INFO)
        if retval != 0 and plan is None and LPG_UNREACHABLE in out:
            return S.UNSOLVABLE_INCOMPLETELY
        if retval != 0 and log_messages is not None:
            lines = [ln.strip() for ln in out.splitlines() if ln.strip() and not ln.startswith(";")]
            how = f"exit code {retval}"
            if retval < 0:
                with contextlib.suppress(ValueError):
                    how = f"killed by {signal.Signals(-retval).name}"
            last = f" after {lines[-1]!r}" if lines else ""
            log_messages.insert(0, LogMessage(LogLevel.ERROR, f"the LPG binary failed ({how}){last}"))
        return original(self, problem, plan, retval, log_messages)

    return status


def _error_text(result: Any) -> str:
    """The reason of a failed solve in one line: the engine's error messages, else the end of its output."""
    from unified_planning.engines.results import LogLevel

    msgs = [m.message.strip() for m in result.log_messages or [] if m.message.strip()]
    errors = [m.message.strip() for m in result.log_messages or [] if m.level == LogLevel.ERROR and m.message.strip()]
    text = "; ".join(errors) if errors else (msgs[-1].splitlines()[-1] if msgs else "")
    return " ".join(f"{result.status.name} {text}".split())[:300]


def preload(engines: list[str]) -> None:
    """Import the engines (and unified_planning.engines) in this process, so forked children share them."""
    from unified_planning.environment import get_environment

    env = get_environment()
    env.credits_stream = None
    for name in engines:
        env.factory.engine(_factory_name(name))
        if name.startswith("lpg"):
            _patch_lpg()


def _factory_name(engine: str) -> str:
    return "lpg" if engine == "lpg-quality" else engine


def _quality_cmd(self: Any, domain_filename: str, problem_filename: str, plan_filename: str) -> list[str]:
    """up-lpg always passes ``-n 1`` (first plan); ``-quality`` must replace it (given both, LPG writes no plan)."""
    from up_lpg.lpg_planner import LPGEngine

    cmd = list(LPGEngine._get_cmd(self, domain_filename, problem_filename, plan_filename))
    i = cmd.index("-n")
    return [*cmd[:i], "-quality", *cmd[i + 2:]]


def _tamer_static_fluents(problem: Any) -> None:
    """up-tamer turns each static fluent into a constant built from its initial values and fails with a
    KeyError on one that has none (``region_time`` when the task keeps no region): such a fluent is left
    an ordinary fluent instead. Only this child's copy of the problem is touched."""
    original = problem.get_static_fluents
    valued = {k.fluent() for k in problem.initial_values}
    problem.get_static_fluents = lambda: {f for f in original() if f in valued}


def _solve_in_child(conn: Connection, engine: str, problem: Any) -> None:
    os.setpgid(0, 0)  # own group: the parent kills planner binaries with us
    # Forked while the parent's progress spinner thread may hold stdout's or stderr's lock (Python 3.12
    # warns about fork in a threaded process): this child writes through fresh streams of its own.
    sys.stdout = os.fdopen(os.dup(1), "w", buffering=1)
    sys.stderr = os.fdopen(os.dup(2), "w", buffering=1)
    t0 = time.perf_counter()
    try:
        from unified_planning.engines import PlanGenerationResultStatus as S

        problem.environment.credits_stream = None
        if engine == "aries":
            os.environ.setdefault("ARIES_ROLL", "false")  # avoids the action-rolling panic (dependencies.md §1.6)
        if engine == "tamer":
            _tamer_static_fluents(problem)
        params = {"-seed": str(LPG_SEED)} if engine.startswith("lpg") else None
        with problem.environment.factory.OneshotPlanner(name=_factory_name(engine), params=params) as planner:
            if engine == "lpg-quality":
                planner._get_cmd = types.MethodType(_quality_cmd, planner)
            planner.skip_checks = True  # LPG "does not support" bounded types yet solves them
            result = planner.solve(problem)
        status = result.status
        actions: list[RawAction] = []
        if status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY) and result.plan is not None:
            plan = result.plan
            if hasattr(plan, "timed_actions"):
                for start, ai, d in plan.timed_actions:
                    actions.append((str(start), ai.action.name, tuple(str(x) for x in ai.actual_parameters), str(d)))
            elif hasattr(plan, "actions"):  # a classical problem's sequential plan: step i at time i
                for i, ai in enumerate(plan.actions):
                    actions.append((str(i), ai.action.name, tuple(str(x) for x in ai.actual_parameters), "0"))
            else:
                raise RuntimeError(f"{engine} returned a {type(plan).__name__}, not a time-triggered or sequential plan")
            outcome = EngineOutcome(engine, "solved", actions)
        elif status == S.UNSOLVABLE_PROVEN:
            outcome = EngineOutcome(engine, "unsolvable-proven")
        elif status == S.UNSOLVABLE_INCOMPLETELY:
            outcome = EngineOutcome(engine, "unsolvable")
        elif status == S.TIMEOUT:
            outcome = EngineOutcome(engine, "timeout")
        else:
            outcome = EngineOutcome(engine, "error", message=_error_text(result))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the parent as a result
        outcome = EngineOutcome(engine, "error", message=f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}")
    outcome.seconds = time.perf_counter() - t0
    try:
        conn.send(outcome)
    finally:
        conn.close()
        os._exit(0)


@dataclass
class _Running:
    engine: str
    proc: Any
    conn: Connection
    started: float


def _kill(run: _Running) -> None:
    pid = run.proc.pid
    if pid is not None:
        for target in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
            with contextlib.suppress(ProcessLookupError, PermissionError):
                target()
    run.proc.join(timeout=1.0)
    run.conn.close()


def _start(ctx: Any, engine: str, problem: Any) -> _Running:
    parent_end, child_end = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_solve_in_child, args=(child_end, engine, problem), daemon=True)
    proc.start()
    child_end.close()
    return _Running(engine, proc, parent_end, time.perf_counter())


def race(
    problem: Any,
    engines: list[str],
    timeout_s: float,
    accept: Any,
    delays: dict[str, float] | None = None,
) -> tuple[EngineOutcome, list[EngineOutcome]]:
    """Run ``engines`` in children; return the first solved outcome that ``accept`` takes.

    ``delays`` staggers the portfolio: an engine starts that many seconds after the first one, or at
    once when every running engine has given up, so a fast engine keeps both cores to itself on the
    problems it wins. ``accept(outcome) -> bool`` is the parent-side validation. Returns (winner, all
    outcomes); the winner is the last failing outcome when none is accepted. Every child still running
    is killed on return, and the whole call never outlasts ``timeout_s`` by more than the kill.
    """
    for e in engines:
        require(e)
    preload(engines)
    ctx = mp.get_context("fork")
    t_begin = time.perf_counter()
    deadline = t_begin + timeout_s
    waiting = sorted(engines, key=lambda e: (delays or {}).get(e, 0.0))
    running: list[_Running] = []
    outcomes: list[EngineOutcome] = []
    retried: set[str] = set()
    try:
        while waiting or running:
            now = time.perf_counter()
            while waiting and (not running or now - t_begin >= (delays or {}).get(waiting[0], 0.0)):
                running.append(_start(ctx, waiting.pop(0), problem))
            left = deadline - time.perf_counter()
            if left <= 0:
                break
            if waiting:
                left = min(left, max(0.0, t_begin + (delays or {}).get(waiting[0], 0.0) - time.perf_counter()))
            ready = wait([r.conn for r in running], timeout=left)
            for ready_conn in ready:
                run = next(r for r in running if r.conn is ready_conn)
                running.remove(run)
                try:
                    outcome: EngineOutcome = run.conn.recv()
                except (EOFError, OSError):
                    code = run.proc.exitcode
                    outcome = EngineOutcome(run.engine, "error", message=f"engine process died (exit code {code})")
                    outcome.seconds = time.perf_counter() - run.started
                _kill(run)
                outcomes.append(outcome)
                log.info("%s: %s in %.3f s %s", outcome.engine, outcome.status, outcome.seconds, outcome.message)
                if outcome.status == "solved" and not outcome.actions and outcome.engine not in retried:
                    # Only called with goals left to reach: an empty plan is an engine that wrote nothing
                    # (LPG's -quality mode, now and then, on a loaded machine), not an answer. Once more.
                    log.info("%s returned an empty plan; running it once more", outcome.engine)
                    retried.add(outcome.engine)
                    running.append(_start(ctx, outcome.engine, problem))
                    continue
                if outcome.status == "solved" and accept(outcome):
                    return outcome, outcomes
                if outcome.status == "solved" and outcome.engine not in retried:
                    # A plan the validator rejects is, from these engines, a file read half-written (LPG's
                    # -quality mode under load, now and then): once more, as for an empty plan.
                    log.info("%s returned a plan the validator rejects; running it once more", outcome.engine)
                    retried.add(outcome.engine)
                    running.append(_start(ctx, outcome.engine, problem))
                    continue
                if outcome.status == "unsolvable-proven":
                    return outcome, outcomes
        for run in running:
            outcomes.append(EngineOutcome(run.engine, "timeout", seconds=time.perf_counter() - run.started))
        for e in waiting:
            outcomes.append(EngineOutcome(e, "timeout", message="not started before the deadline"))
    finally:
        for run in running:
            _kill(run)
    return outcomes[-1], outcomes
