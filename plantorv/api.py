"""The Python face of plantorv: the calls a script needs, each a thin wrapper over the layer that owns it.

::

    import plantorv as pv

    world = pv.demo_world("trays")                    # or a frame of your own: pv.load_frame(rgb, depth, rig)
    frame = pv.render_frame(world)
    scene = pv.perceive(frame, labels=world.labels)
    kb = pv.facts(scene)
    goal = pv.parse_goal("put blocks in matching trays", kb.state)
    plan = pv.plan(kb.state, goal)
    report = pv.execute(plan, scene, pv.make_robot("sim", world=world))

    result = pv.solve("put blocks in matching trays")  # the whole closed loop, replanning, verified

Heavy libraries load on first use, as in the CLI; every failure is a :class:`plantorv.errors.PlantorvError`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from plantorv.cli.solve.loop import SolveResult
    from plantorv.execution.compiler import CompiledTree
    from plantorv.execution.robot import Robot
    from plantorv.execution.runner import ExecutionReport
    from plantorv.knowledge.facts import KnowledgeBase
    from plantorv.model import RGBDFrame, RGBDRig, Scene
    from plantorv.model.plan import Plan
    from plantorv.model.symbolic import Goal, SymbolicState
    from plantorv.sim.world import World


def demo_world(name: str = "trays") -> World:
    """A built-in simulator scene (``trays``, ``sort-trays``, ``tower``, ``colors``) or any ``sim:`` source
    (``sim:random:SEED:N``, ``sim:file:PATH``)."""
    from plantorv.sim.scenes import load_world
    from plantorv.sim.source import as_sim_source

    return load_world(as_sim_source(name))


def render_frame(world: World, *, scale: float = 1.0, seed: int = 0, rig: RGBDRig | None = None) -> RGBDFrame:
    """An RGB-D frame of ``world`` through the simulator's Femto Mega rig (or ``rig``)."""
    from plantorv.sim.render import RenderSettings, render
    from plantorv.sim.rig import default_rig

    rig = rig or default_rig(scale=scale)
    return render(world, rig, RenderSettings(seed=seed, aruco=False)).frame(rig, name=world.name)


def load_frame(rgb: str | Path, depth: str | Path, rig: str | Path | RGBDRig) -> RGBDFrame:
    """A real frame from files: a colour image, a depth image and a rig (YAML file, preset name or object)."""
    from plantorv.io.framefile import load_frame as _load
    from plantorv.io.rigfile import load_rig

    return _load(rgb, depth, rig if not isinstance(rig, str | Path) else load_rig(rig))


def perceive(frame: RGBDFrame, **options: Any) -> Scene:
    """Frame → scene (:func:`plantorv.perception.pipeline.perceive`; ``segmenter=``, ``annotator=``,
    ``labels=``, ...)."""
    from plantorv.perception.pipeline import perceive as _perceive

    return _perceive(frame, **options)


def facts(scene: Scene) -> KnowledgeBase:
    """Scene → clingo facts, derived relations and the symbolic state, with grasp access (hemmed/frees)
    as the solve loop sees it."""
    from plantorv.cli.access import knowledge_of

    kb: KnowledgeBase = knowledge_of(scene)
    return kb


def parse_goal(instruction: str, state: SymbolicState, **options: Any) -> Goal:
    """Sentence → goal atoms over ``state``, checked (:func:`plantorv.knowledge.goals.parse_instruction`)."""
    from plantorv.knowledge.goals import parse_instruction

    return parse_instruction(instruction, state, **options)


def plan(state: SymbolicState, goal: Goal, *, planner: str = "auto", timeout_s: float = 60.0, domain: str = "auto",
         arms: int | None = None) -> Plan:
    """Goal → validated, ε-separated temporal plan, by the registry's ``planner`` backend."""
    from plantorv.planning.backends import make_planner

    return make_planner(planner, timeout_s=timeout_s, domain=domain, arms=arms).plan(state, goal)


def compile_tree(plan: Plan, **options: Any) -> CompiledTree:
    """Plan → py_trees behaviour tree (:func:`plantorv.execution.compiler.compile_plan`)."""
    from plantorv.execution.compiler import compile_plan

    return compile_plan(plan, **options)


def make_robot(spec: str = "sim", *, world: World | None = None, **options: Any) -> Robot:
    """``sim`` (needs ``world``), ``mock[:FAULT]`` or ``ur3://HOST``; constructed, not connected."""
    from plantorv.execution.inputs import make_robot as _make

    return _make(spec, world=world, **options)


def execute(plan: Plan, scene: Scene | None, robot: Robot, **options: Any) -> ExecutionReport:
    """Run the plan's tree on ``robot`` (:func:`plantorv.execution.runner.execute_plan`; ``speed=``, ...)."""
    from plantorv.execution.runner import execute_plan
    from plantorv.perception.footprints import complete_footprints

    return execute_plan(plan, complete_footprints(scene) if scene is not None else None, robot, **options)


def solve(instruction: str, *, scene: str = "trays", robot: str = "sim", out: str | Path | None = None,
          planner: str = "auto", max_replans: int = 2, execute: bool = False,
          progress: Callable[[str, str, bool], None] | None = None, **options: Any) -> SolveResult:
    """The closed loop of ``plantorv solve`` on a simulator scene: perceive, plan, execute, look again,
    verify, replan on failure. Writes the run folder ``out`` (default ``runs/run-<time>``) and returns the
    outcome; ``options`` are :class:`plantorv.cli.solve.loop.SolveOptions` fields. ``execute`` must be
    True for a real robot to move."""
    from plantorv.cli.solve.loop import SolveOptions, run_solve
    from plantorv.cli.solve.preflight import preflight
    from plantorv.cli.solve.runfolder import RunFolder, default_run_dir
    from plantorv.cli.solve.sources import SimSource
    from plantorv.execution.safety import SafetyLimits

    opts = SolveOptions(instruction=instruction, robot=robot, planner=planner, max_replans=max_replans,
                        execute=execute, limits=options.pop("limits", None) or SafetyLimits(), **options)
    source = SimSource.from_spec(scene)
    preflight(opts, source)
    run = RunFolder.create(Path(out) if out is not None else default_run_dir(), instruction, {"source": scene})
    try:
        result = run_solve(opts, run, source, progress) if progress is not None else run_solve(opts, run, source)
    except BaseException as exc:
        run.finish("interrupted" if isinstance(exc, KeyboardInterrupt) else "failed", f"{type(exc).__name__}: {exc}")
        raise
    run.publish_latest()
    run.finish(result.outcome, result.reason)
    return result
