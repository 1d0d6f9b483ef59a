"""What the execution commands read: plan files, robot specs (``sim``, ``mock[:FAULT]``,
``ur3://HOST``) and the simulated world a scene came from."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError

from plantorv.errors import InputError, SimError, UnknownBackendError
from plantorv.execution.robot import Robot
from plantorv.execution.safety import SafetyLimits
from plantorv.io.jsonfile import read_json
from plantorv.model.plan import PLAN_SCHEMA_VERSION, Plan
from plantorv.model.scene import Scene
from plantorv.sim.source import is_sim_source


def load_plan(path: str | Path) -> Plan:
    p = Path(path)
    data = read_json(p, what="plan file", missing="plan file not found; write one with `plantorv plan`")
    if not isinstance(data, dict):
        raise InputError("a plan file is a JSON object", source=p)
    for key in ("domain", "actions"):
        if key not in data:
            raise InputError("required field is missing; write plans with `plantorv plan`", source=p, field=key)
    if data.get("schema_version", PLAN_SCHEMA_VERSION) != PLAN_SCHEMA_VERSION:
        raise InputError(f"unsupported plan schema {data.get('schema_version')!r}; this plantorv reads {PLAN_SCHEMA_VERSION!r}", source=p)
    try:
        return Plan.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(x) for x in err.get("loc", ()))
        raise InputError(str(err.get("msg", "invalid")).removeprefix("Value error, "), source=p, field=where or None) from exc


def check_plan_matches_scene(plan: Plan, scene: Scene, plan_path: str | Path, scene_path: str | Path) -> None:
    """Refuse, before any robot is contacted, a plan whose objects are not in the scene it is run with."""
    ids = {o.id for o in scene.objects}
    regions = {r.symbol for r in plan.state.regions}
    for a in plan.actions:
        for st in a.steps:
            for sym, what in ((st.object, "object"), (st.target, "target")):
                if sym is None or sym in regions:
                    continue
                sid = plan.symbols.get(sym, sym)
                if sid not in ids:
                    raise InputError(
                        f"action a{a.index} {a.label()} uses {what} {sym!r} (scene id {sid!r}), which scene "
                        f"{scene_path} does not have; plan and scene do not match — re-plan for this scene",
                        source=plan_path,
                    )


def scene_path_for(plan: Plan, plan_path: Path, scene: Path | None) -> Path | str | None:
    """The scene a plan was made for: ``--scene``, else the plan's ``scene_file`` (a path, relative to
    the plan file when it does not exist as given, or a ``sim:...`` source)."""
    if scene is not None:
        return scene
    if plan.scene_file and is_sim_source(plan.scene_file):
        return plan.scene_file
    if plan.scene_file:
        candidate = Path(plan.scene_file)
        return candidate if candidate.is_absolute() or candidate.exists() else plan_path.parent / candidate
    return None


def load_plan_scene(source: Path | str) -> Scene:
    """Read the scene file, or build the ground-truth scene of a ``sim:...`` source."""
    if isinstance(source, str) and is_sim_source(source):
        from plantorv.sim.scene import load_scene_or_sim

        return load_scene_or_sim(source)
    from plantorv.io.scenefile import load_scene

    return load_scene(source)


def make_robot(spec: str, *, world: Any = None, limits: SafetyLimits | None = None) -> Robot:
    """A robot from a ``--robot`` spec (``KIND`` or ``KIND:REST`` or ``KIND://REST``), through the backend
    registry: the kind names the ``robot`` backend, whose ``from_spec`` reads the rest. Constructing does
    not connect."""
    from plantorv import registry

    kind, _, rest = spec.partition("://") if "://" in spec else spec.partition(":")
    if kind not in registry.names("robot"):
        raise UnknownBackendError(f"unknown robot {spec!r}; use sim, mock[:FAULT] or ur3://HOST "
                                  f"(robot backends: {', '.join(registry.names('robot'))})")
    robot: Robot = registry.load("robot", kind).from_spec(rest, world=world, limits=limits)
    return robot


def world_for_scene(scene: Scene, world_file: Path | None = None) -> Any:
    """The sim world a scene was rendered from (its provenance source), or ``world_file``."""
    from plantorv.sim.scenes import load_world
    from plantorv.sim.world import World

    if world_file is not None:
        return World.load(world_file)
    source = scene.provenance.source
    if not is_sim_source(source):
        raise SimError(
            f"the scene's source {source or '(none)'!r} is not a simulator scene; --robot sim needs a scene from "
            "`plantorv sim` (source sim:demo:<name> or sim:file:<path>) or --world FILE"
        )
    return load_world(source)
