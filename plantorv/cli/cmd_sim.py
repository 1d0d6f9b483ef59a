"""``plantorv sim ...``: the embedded synthetic world (render datasets, list and show scenes)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from plantorv.sim.source import demo_source, file_source, random_source

if TYPE_CHECKING:
    from plantorv.sim.world import World


def register(app: typer.Typer) -> None:
    sim = typer.Typer(help="Synthetic tabletop scenes: render RGB-D frames, markers and ground truth.", no_args_is_help=True)
    sim.command("render", help="Render synthetic frames into the dataset layout (rgb, depth, rgb_aruco, ground_truth, rig.yaml).")(render)
    sim.command("demos", help="List the built-in demo scenes and their label lists.")(demos)
    sim.command("show", help="Print a readable summary of a scene: objects, sizes, poses, supports.")(show)
    app.add_typer(sim, name="sim")


def _pick_worlds(scenes: int | None, seed: int, demo: str | None, world_file: Path | None = None) -> list[tuple[World, str]]:
    from plantorv.errors import InputError
    from plantorv.sim.scenes import DEFAULT_DEMO, demo_world, load_world, random_world

    if sum(x is not None for x in (scenes, demo, world_file)) > 1:
        raise InputError("give only one of --scenes N (random scenes), --demo NAME or --world FILE", field="--demo")
    if world_file is not None:
        source = file_source(world_file.resolve())
        return [(load_world(source), source)]
    if scenes is not None:
        if scenes < 1:
            raise InputError(f"must be at least 1, got {scenes}", field="--scenes")
        return [(random_world(seed, k), random_source(seed, k)) for k in range(1, scenes + 1)]
    name = demo or DEFAULT_DEMO
    return [(demo_world(name), demo_source(name))]


def render(
    out: Path = typer.Option(..., "--out", "-o", help="Output dataset folder (created if missing)."),
    scenes: int = typer.Option(None, "--scenes", "-n", help="Number of random scenes (frames 1..N)."),
    seed: int = typer.Option(0, "--seed", "-s", help="Seed of the random scenes and the sensor noise."),
    demo: str = typer.Option(None, "--demo", "-d", help="A built-in demo scene (see `plantorv sim demos`); default: trays."),
    no_noise: bool = typer.Option(False, "--no-noise", help="Ideal sensor: no depth noise, dropouts or colour noise."),
    scale: float = typer.Option(1.0, "--scale", help="Scale the camera resolution (e.g. 0.25 for quick tests)."),
    marker_side: float = typer.Option(0.03, "--marker-side", help="ArUco marker side in metres (shrunk to fit small objects)."),
    world_file: Path = typer.Option(None, "--world", help="Render a saved world JSON (or a ground-truth JSON) instead."),
) -> None:
    from plantorv.errors import InputError
    from plantorv.sim.dataset import ensure_writable, render_dataset
    from plantorv.sim.render import RenderSettings
    from plantorv.sim.rig import default_rig

    if not 0.05 <= scale <= 2.0:
        raise InputError(f"must be between 0.05 and 2, got {scale}", field="--scale")
    if not 0.005 < marker_side <= 0.2:
        raise InputError(f"must be between 0.005 and 0.2 m, got {marker_side}", field="--marker-side")
    worlds = _pick_worlds(scenes, seed, demo, world_file)
    ensure_writable(out)
    rig = default_rig(scale)
    settings = RenderSettings.noiseless(seed=seed, marker_side_m=marker_side) if no_noise else RenderSettings(seed=seed, marker_side_m=marker_side)
    frames = render_dataset(out, worlds, rig, settings)
    typer.echo(f"wrote {len(frames)} frame(s) to {out} ({rig.color.width}x{rig.color.height} colour, "
               f"{rig.depth_camera.width}x{rig.depth_camera.height} depth)")


def demos() -> None:
    from plantorv.sim.scenes import DEFAULT_DEMO, DEMOS, demo_world

    for name in DEMOS:
        w = demo_world(name)
        mark = " (default)" if name == DEFAULT_DEMO else ""
        typer.echo(f"{name}{mark}: {len(w)} objects; labels: {', '.join(w.labels)}")


def show(
    demo: str = typer.Option(None, "--demo", "-d", help="A built-in demo scene (default: trays)."),
    seed: int = typer.Option(None, "--seed", "-s", help="Show random scene --index of this seed instead."),
    index: int = typer.Option(1, "--index", help="Which random scene of --seed."),
    world_file: Path = typer.Option(None, "--world", help="A world JSON or ground-truth JSON file."),
) -> None:
    from plantorv.errors import InputError
    from plantorv.sim.scenes import DEFAULT_DEMO, load_world

    given = [x is not None for x in (demo, seed, world_file)]
    if sum(given) > 1:
        raise InputError("give one of --demo, --seed or --world", field="--demo")
    if world_file is not None:
        source = file_source(world_file)
    elif seed is not None:
        source = random_source(seed, index)
    else:
        source = demo_source(demo or DEFAULT_DEMO)
    typer.echo(describe(load_world(source), source))


def describe(world: World, source: str) -> str:
    import math

    lines = [f"scene {world.name} ({source}): {len(world)} objects", f"labels: {', '.join(world.labels)}"]
    lines.append(f"{'id':<22} {'tag':<22} {'kind':<9} {'size (cm)':<17} {'x,y (m)':<14} {'yaw':>5}  support")
    for o in world.objects:
        size = "x".join(f"{s * 100:.1f}" for s in o.size_m)
        where = "held by gripper" if o.id in world.held else ("on table" if o.support == "table" else
                                                              f"in {o.support}" if world.get(o.support).kind == "tray" else f"on {o.support}")
        lines.append(f"{o.id:<22} {o.name:<22} {o.kind:<9} {size:<17} {o.x:+.3f},{o.y:+.3f} {math.degrees(o.yaw):5.0f}  {where}")
    return "\n".join(lines)
