"""Planning: temporal tray sorting (N objects) and towers from scattered blocks, per engine and `auto`,
plus end-to-end `plantorv plan` against a minimal script that imports only the chosen engine.

Engine times are wall times of one bounded solve (fork + solve + send back), engines pre-imported; every
plan counted here was validated by the time-triggered validator. Tamer is capped (it ignores timeouts;
our child process is killed), and a capped run is reported as "> cap".
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench.common import Row
from plantorv.errors import PlanningError
from plantorv.model.symbolic import Arm, Atom, Goal, ObjectSymbol, SymbolicState
from plantorv.planning import convert, engines
from plantorv.planning.solve import plan_goal, portfolio, prepare, schedule

GROUP = "planning"
ROOT = Path(__file__).resolve().parent.parent


def tray_task(n: int) -> tuple[SymbolicState, Goal]:
    objs = [
        ObjectSymbol(symbol="red_tray", scene_id="t1", type="tray", position_m=(0.32, 0.2, 0.0)),
        ObjectSymbol(symbol="blue_tray", scene_id="t2", type="tray", position_m=(0.32, -0.2, 0.0)),
    ]
    atoms, goal = [], []
    for i in range(n):
        s = f"block{i + 1}"
        objs.append(ObjectSymbol(symbol=s, scene_id=f"o{i}", type="block", graspable=True,
                                 position_m=(0.18 + 0.012 * (i % 10), -0.12 + 0.024 * (i // 10), 0.02)))
        atoms.append(Atom(predicate="on_table", args=(s,)))
        goal.append(Atom(predicate="in", args=(s, "red_tray" if i % 2 == 0 else "blue_tray")))
    return SymbolicState(objects=tuple(objs), atoms=tuple(atoms), arms=(Arm(),)), Goal(instruction="", atoms=tuple(goal))


def tower_task(n: int) -> tuple[SymbolicState, Goal]:
    objs, atoms = [], []
    stacks: list[list[str]] = [[], [], []]
    for k, i in enumerate((j * 5 + 3) % n for j in range(n)):
        stacks[k % 3].append(f"b{i + 1}")
    for si, st in enumerate(stacks):
        for h, s in enumerate(st):
            objs.append(ObjectSymbol(symbol=s, scene_id=s, type="block", graspable=True,
                                     position_m=(0.25, -0.12 + 0.12 * si, 0.02 + 0.04 * h)))
            atoms.append(Atom(predicate="on_table", args=(s,)) if h == 0 else Atom(predicate="on", args=(s, st[h - 1])))
    goal = tuple(Atom(predicate="on", args=(f"b{i}", f"b{i + 1}")) for i in range(1, n))
    goal += (Atom(predicate="on_table", args=(f"b{n}",)),)
    return SymbolicState(objects=tuple(objs), atoms=tuple(atoms)), Goal(instruction="", atoms=goal)


def _accept(problem: object) -> object:
    # As in plan_goal: an invalid plan (LPG's -quality mode now and then returns one with unmet goals) is
    # rejected, and the race goes on, rather than ending the benchmark.
    def accept(o: engines.EngineOutcome) -> bool:
        try:
            convert.validate(problem, convert.to_up_plan(problem, o.actions), o.engine)
        except PlanningError:
            return False
        return True

    return accept


def _solve_time(problem: object, names: list[str], cap: float, delays: dict[str, float]) -> tuple[float | None, int, str]:
    """Wall time of one bounded, validated solve (None when capped)."""
    t0 = time.perf_counter()
    winner, _ = engines.race(problem, names, cap, _accept(problem), delays)
    dt = time.perf_counter() - t0
    return (dt, len(winner.actions), winner.engine) if winner.status == "solved" else (None, 0, "")


def _median(xs: list[float | None]) -> float | None:
    return None if any(x is None for x in xs) else statistics.median([x for x in xs if x is not None])


def _family(label: str, cases: list[tuple[int, tuple[SymbolicState, Goal]]], cap: float,
            repeat: int, quality: bool = False) -> tuple[list[Row], dict[int, float]]:
    rows: list[Row] = []
    auto_by_n: dict[int, float] = {}
    for n, (state, goal) in cases:
        task, _, problem = prepare(state, goal)
        names = portfolio("auto")
        delays = schedule(names, task)
        samples: dict[str, list[float | None]] = {"lpg": [], "tamer": [], "auto": []}
        acts: dict[str, int] = {}
        won = ""
        for r in range(repeat):  # interleaved, so load changes hit every engine alike
            for e in ("lpg", "auto", "tamer"):
                if e == "tamer" and (r > 0 and samples["tamer"][0] is None or r > 0 and (samples["tamer"][0] or 0) > 5):
                    continue  # a capped or slow Tamer run is measured once
                t, k, w = _solve_time(problem, names if e == "auto" else [e], cap, delays if e == "auto" else {})
                samples[e].append(t)
                acts[e] = k
                won = w if e == "auto" else won
        med = {e: _median(v) for e, v in samples.items()}
        t_plan = time.perf_counter()
        plan = plan_goal(state, goal, planner="auto", timeout_s=cap)
        t_plan = time.perf_counter() - t_plan
        ta = med["auto"] or float("nan")
        auto_by_n[n] = ta
        solved = {e: t for e, t in med.items() if e != "auto" and t is not None}
        fastest = min(solved, key=lambda e: solved[e]) if solved else "none"
        notes = [f"{e} {med[e]:.3f} s ({acts[e]} acts)" if med[e] is not None else f"{e} > {cap:g} s cap"
                 for e in ("lpg", "tamer")]
        if quality:  # plan length matters on a robot: LPG's -quality mode, once
            tq, kq, _ = _solve_time(problem, ["lpg-quality"], cap, {})
            notes.append(f"lpg-quality {tq:.3f} s ({kq} acts)" if tq is not None else f"lpg-quality > {cap:g} s")
        tamer = med["tamer"]
        vs_tamer = f"auto/tamer {ta / tamer:.3f}" if tamer else f"auto/tamer < {ta / cap:.3f} (tamer capped at {cap:g} s)"
        rows.append(Row(GROUP, f"{label} N={n}: auto vs fastest engine", ta, fastest, solved.get(fastest),
                        f"auto won by {won}, {acts['auto']} acts, validated; {'; '.join(notes)}; {vs_tamer}; "
                        f"whole plan_goal {t_plan:.3f} s ({len(plan.actions)} acts, {len(plan.orderings)} orderings)"))
    return rows, auto_by_n


def _scene_json(n: int) -> dict:  # type: ignore[type-arg]
    def obj(oid: str, color: str, shape: str, xy: tuple[float, float], size: tuple[float, float, float]) -> dict:  # type: ignore[type-arg]
        return {"id": oid, "tag": f"{color} {shape}", "attributes": {"color": color, "shape": shape},
                "bbox": [10, 10, 20, 20], "centroid_px": [20.0, 20.0], "depth_mm": 700.0, "depth_method": "ground-truth",
                "depth_spread_mm": 2.0, "position_camera_m": [xy[0], xy[1], 0.7],
                "position_base_m": [xy[0], xy[1], size[2] / 2], "size_m": list(size), "confidence": 0.9}

    objs = [obj("t1", "red", "tray", (0.32, 0.22), (0.2, 0.15, 0.05)), obj("t2", "blue", "tray", (0.32, -0.22), (0.2, 0.15, 0.05))]
    for i in range(n):
        objs.append(obj(f"b{i}", "red" if i % 2 == 0 else "blue", "block",
                        (0.15 + 0.05 * (i % 4), -0.1 + 0.05 * (i // 4)), (0.03, 0.03, 0.03)))
    return {"image_size": {"width": 640, "height": 480}, "objects": objs}


MINIMAL = r"""
import sys
from unified_planning.io import PDDLReader
import unified_planning.engines  # noqa: F401 (what any UP script pays)
from unified_planning.environment import get_environment
env = get_environment(); env.credits_stream = None
engine = sys.argv[3]
if engine == "lpg":  # the LPG temporal plan-parse fix, as any script needs it
    from up_lpg.lpg_planner import LPGEngine
    orig = LPGEngine._plan_from_file
    def fixed(self, problem, fn, get):
        t = open(fn).read(); open(fn, "w").write(t.replace("])", "]")); return orig(self, problem, fn, get)
    LPGEngine._plan_from_file = fixed
p = PDDLReader().parse_problem(sys.argv[1], sys.argv[2])
with env.factory.OneshotPlanner(name=engine) as planner:
    r = planner.solve(p)
assert r.plan is not None, r.status
"""


def _timed(cmd: list[str]) -> tuple[float, float]:
    """(wall, CPU of the process tree) of one run."""
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT, timeout=120)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _end_to_end(n: int, repeat: int) -> Row:
    exe = str(Path(sys.executable).with_name("plantorv"))
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        scene = d / "scene.json"
        scene.write_text(json.dumps(_scene_json(n)))
        # the knowledge layer names same-coloured blocks itself: read its symbols to write the goal
        from plantorv.io.scenefile import load_scene
        from plantorv.knowledge.facts import build_state

        st = build_state(load_scene(scene))
        goal = ", ".join(f"in({o.symbol},{o.color}_tray)" for o in st.objects if o.type == "block")
        cmd = [exe, "plan", str(scene), "--goal", goal, "-o", str(d / "plan.json")]
        subprocess.run(cmd, check=True, capture_output=True, cwd=ROOT, timeout=120)
        engine = json.loads((d / "plan.json").read_text())["engine"]
        subprocess.run([exe, "pddl", str(scene), "--goal", goal, "-o", str(d / "pddl")], check=True,
                       capture_output=True, cwd=ROOT, timeout=120)
        script = d / "minimal.py"
        script.write_text(MINIMAL)
        peer_cmd = [sys.executable, str(script), str(d / "pddl/domain.pddl"), str(d / "pddl/problem.pddl"), engine]
        ours, peer = [], []
        for _ in range(repeat):  # interleaved
            ours.append(_timed(cmd))
            peer.append(_timed(peer_cmd))
    ow, oc = statistics.median(x[0] for x in ours), statistics.median(x[1] for x in ours)
    pw, pc = statistics.median(x[0] for x in peer), statistics.median(x[1] for x in peer)
    return Row(GROUP, f"end-to-end `plantorv plan` tray N={n} (scene file → KB → validated plan.json)", ow,
               f"minimal UP script ({engine} only, PDDL in)", pw,
               f"median of {repeat}; CPU {oc:.2f} s vs {pc:.2f} s ({oc / pc:.2f}x); target ≤ 1.3x")


def _two_arms(n: int, cap: float) -> Row:
    """Makespan with two arms against one, tray sorting N objects (the auto planner, moves re-assigned)."""
    st, g = tray_task(n)
    t0 = time.perf_counter()
    try:
        two = plan_goal(st, g, planner="auto", timeout_s=cap * 4, arms=2)
        secs = time.perf_counter() - t0
        one = plan_goal(st, g, planner="auto", timeout_s=cap * 4, arms=1)
    except PlanningError as exc:
        return Row(GROUP, f"two arms: tray sorting N={n}", None, note=f"failed: {exc}"[:120])
    by_tray: dict[str, float] = {}
    for a in one.actions:
        by_tray[a.parameters[-1]] = by_tray.get(a.parameters[-1], 0.0) + a.duration
    return Row(GROUP, f"two arms: tray sorting N={n} (makespan, auto, moves re-assigned)", secs, "", None,
               f"2 arms {two.makespan:.1f} s vs 1 arm {one.makespan:.1f} s = {two.makespan / one.makespan:.2f}x "
               f"(target ≤ 0.6x; a whole move locks its tray: the busier tray alone takes "
               f"{max(by_tray.values()) / one.makespan:.2f}x)")


def run(quick: bool = False) -> list[Row]:
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    cap = 5.0 if quick else 30.0
    engines.preload(["lpg", "tamer"])
    tray_ns = [5, 10] if quick else [5, 10, 20, 50, 100]
    tower_ns = [3, 6] if quick else [3, 6, 9, 12]
    repeat = 1 if quick else 5
    rows, auto_tray = _family("tray sorting", [(n, tray_task(n)) for n in tray_ns], cap, repeat)
    if 100 in auto_tray and 50 in auto_tray:
        rows.append(Row(GROUP, "tray sorting auto: time(N=100) vs time(N=50)", auto_tray[100], "auto N=50",
                        auto_tray[50], "target ratio ≤ 2.5"))
    tower_rows, _ = _family("tower from 3 scattered stacks", [(n, tower_task(n)) for n in tower_ns], cap, repeat,
                            quality=True)
    rows += tower_rows
    rows.append(_end_to_end(10 if quick else 20, 1 if quick else 5))
    rows += [_two_arms(n, cap) for n in ([8, 20] if quick else [8, 20, 50])]
    return rows
