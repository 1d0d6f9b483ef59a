"""``plantorv solve`` (one sentence to a verified task), ``plantorv demo`` (the paper's robot demos in the
simulator) and ``plantorv report`` (the summary of a past run)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import typer

from plantorv.sim.source import demo_source

# The paper's three robot demonstrations (Sec. "Robot Demonstration"), as task texts, plus the default scene.
DEMO_TASKS: dict[str, str] = {
    "sort-trays": "place the measuring tape and the orange box inside the red tray, and the black charger and "
                  "the black power adapter inside the blue tray",
    "tower": "place the yellow block in the blue tray, place the red block on top of it and finally place the "
             "orange block in between the two trays",
    "colors": "put the blue blocks in the blue tray and the red blocks in the red tray",
    "trays": "put blocks in matching trays",
}
PAPER_DEMOS = ("sort-trays", "tower", "colors")


def register(app: typer.Typer) -> None:
    app.command("solve", help="One sentence to a finished task: perceive, plan, execute, look again, verify.")(solve)
    app.command("demo", help="Run the paper's robot demonstrations in the simulator (each also with an injected "
                              "grasp failure that replanning recovers).")(demo)
    app.command("report", help="Print the summary of a past `solve` run folder.")(report)


def _process_age_s() -> float | None:
    """Seconds since this process started (Linux), to measure the share of start-up imports."""
    try:
        start_ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return None


def solve(
    instruction: str = typer.Argument(..., help="What to do, in English (quote it)."),
    demo_scene: str = typer.Option(None, "--demo", help="Simulator scene to act on (default: trays)."),
    scene_dir: Path = typer.Option(None, "--scene-dir", help="Dataset folder (rgb/, depth/, rig.yaml)."),
    frame: int = typer.Option(1, "--frame", help="Frame number in --scene-dir."),
    rgb: Path = typer.Option(None, "--rgb", help="Colour image of a real rig."),
    depth: Path = typer.Option(None, "--depth", help="Depth image (uint16) of a real rig."),
    rig: str = typer.Option(None, "--rig", help="Rig YAML or preset name (for --rgb/--depth)."),
    after_rgb: Path = typer.Option(None, "--after-rgb", help="Colour image taken after execution (verification)."),
    after_depth: Path = typer.Option(None, "--after-depth", help="Depth image taken after execution (verification)."),
    labels: str = typer.Option(None, "--labels", help="Closed label list, one per line."),
    robot: str = typer.Option(None, "--robot", "-r", help="sim (default), mock[:FAULT] or ur3://HOST."),
    execute: bool = typer.Option(False, "--execute", help="Really move a ur3 (otherwise a dry run)."),
    yes: bool = typer.Option(False, "--yes", "-y", help="Do not ask before moving a real robot."),
    planner: str = typer.Option(None, "--planner", help="auto, lpg, tamer, ..."),
    timeout: float = typer.Option(None, "--timeout", help="Planner wall-clock bound, seconds."),
    domain: str = typer.Option(None, "--domain", help="auto, tray-sorting, stacking or tabletop."),
    segmenter: str = typer.Option(None, "--segmenter", help="geometric (default), sam-onnx, concept-http."),
    annotator: str = typer.Option(None, "--annotator", help="heuristic (default), openai, anthropic, vlm-only."),
    depth_source: str = typer.Option(None, "--depth-source", help="sensor (default) or onnx-mono."),
    depth_method: str = typer.Option(None, "--depth-method", help="mask-median (default) or bbox-center."),
    endpoint: str = typer.Option(None, "--endpoint", help="VLM endpoint base URL."),
    model: str = typer.Option(None, "--model", help="VLM model name."),
    api_key_env: str = typer.Option(None, "--api-key-env", help="Environment variable holding the API key."),
    model_dir: Path = typer.Option(None, "--model-dir", help="Folder with ONNX model files."),
    config: Path = typer.Option(None, "--config", help="TOML config file (see README)."),
    out: Path = typer.Option(None, "--out", "-o", help="Run folder (default: runs/run-<timestamp>)."),
    max_replans: int = typer.Option(None, "--max-replans", help="How many times to replan after a failure."),
    speed: float = typer.Option(None, "--speed", help="Tool speed, m/s."),
    scale: float = typer.Option(1.0, "--scale", help="Simulator camera resolution scale (1 = 1920x1080)."),
    slip: int = typer.Option(0, "--inject-grasp-failures", help="Simulator: make this many grasps slip."),
    joints: str = typer.Option(None, "--joints", help="The arm's six joint angles (rad) in the first photo: its "
                               "links are kept out of the objects (later photos use the robot's own)."),
) -> None:
    started = _process_age_s()
    t_enter = time.perf_counter()
    from plantorv.cli.config import load_config

    cfg = load_config(config)
    opts, source_desc = _options(cfg, instruction, robot, execute, yes, planner, timeout, domain, segmenter,
                                 annotator, depth_source, depth_method, endpoint, model, api_key_env, model_dir,
                                 max_replans, speed, slip)
    from plantorv.cli.cmd_perceive import parse_joints

    opts.joints = parse_joints(joints)
    source = _source(demo_scene, scene_dir, frame, rgb, depth, rig or cfg.rig, after_rgb, after_depth,
                     labels or cfg.perception.labels, scale)
    from plantorv.cli.solve.preflight import preflight

    preflight(opts, source)
    _run(instruction, opts, source, out or (Path(cfg.run.out_dir) if cfg.run.out_dir else None),
         {**cfg.redacted(), "source": source_desc or source.name}, started, t_enter)


def _options(cfg: Any, instruction: str, robot: str | None, execute: bool, yes: bool, planner: str | None,
             timeout: float | None, domain: str | None, segmenter: str | None, annotator: str | None,
             depth_source: str | None, depth_method: str | None, endpoint: str | None, model: str | None,
             api_key_env: str | None, model_dir: Path | None, max_replans: int | None, speed: float | None,
             slip: int) -> tuple[Any, str]:
    import sys

    from plantorv.cli.solve.loop import SolveOptions
    from plantorv.errors import InputError
    from plantorv.execution.safety import SafetyLimits
    from plantorv.perception.base import BackendOptions

    p = cfg.perception
    if timeout is not None and timeout <= 0:
        raise InputError(f"--timeout must be positive, got {timeout:g}", field="--timeout")
    if speed is not None and speed <= 0:
        raise InputError(f"--speed must be positive, got {speed:g}", field="--speed")
    if max_replans is not None and max_replans < 0:
        raise InputError(f"--max-replans must be 0 or more, got {max_replans}", field="--max-replans")
    if slip < 0:
        raise InputError(f"--inject-grasp-failures must be 0 or more, got {slip}", field="--inject-grasp-failures")
    md = model_dir or (Path(p.model_dir) if p.model_dir else None)
    backend = BackendOptions(
        model_dir=md, endpoint=endpoint or p.endpoint, model=model or p.model,
        api_key_env=api_key_env or p.api_key_env, timeout_s=p.timeout_s,
        cache_dir=Path(p.cache_dir) if p.cache_dir else None, extra=dict(p.options),
    )
    ws = cfg.robot.workspace
    limits = SafetyLimits(workspace_min_m=tuple(ws.min), workspace_max_m=tuple(ws.max))
    robot_spec = robot or cfg.robot.backend
    confirm: Callable[[str], bool] | None = None
    if yes:
        confirm = _always_yes
    elif sys.stdin.isatty():
        confirm = _ask
    opts = SolveOptions(
        instruction=instruction, segmenter=segmenter or p.segmenter, annotator=annotator or p.annotator,
        depth_source=depth_source or p.depth_source, depth_method=depth_method or p.depth_method,
        backend_options=backend, parser=cfg.knowledge.parser,
        parser_options={k: v for k, v in cfg.knowledge.model_dump().items() if k != "parser" and v is not None} or None,
        planner=planner or cfg.planning.planner, timeout_s=timeout or cfg.planning.timeout_s,
        domain=domain or cfg.planning.domain or "auto", arms=cfg.planning.arms if cfg.planning.arms > 1 else None,
        robot=robot_spec, execute=execute, confirm=confirm, speed=speed or cfg.robot.speed,
        accel=cfg.robot.acceleration, limits=limits,
        max_replans=cfg.run.max_replans if max_replans is None else max_replans, slip_grasps=slip,
        min_depth_confidence=p.min_depth_confidence,
    )
    return opts, ""


def _always_yes(_question: str) -> bool:
    return True


def _ask(question: str) -> bool:
    return bool(typer.confirm(question, default=False))


def _source(demo_scene: str | None, scene_dir: Path | None, frame: int, rgb: Path | None, depth: Path | None,
            rig: str | None, after_rgb: Path | None, after_depth: Path | None, labels: str | None, scale: float) -> Any:
    from plantorv.cli.solve.sources import FileSource, SimSource, dataset_source, read_labels
    from plantorv.errors import InputError

    given = [n for n, v in (("--demo", demo_scene), ("--scene-dir", scene_dir), ("--rgb/--depth", rgb or depth)) if v]
    if len(given) > 1:
        raise InputError(f"choose one input: {' or '.join(given)}", field=given[0])
    if scene_dir is not None:
        return dataset_source(scene_dir, frame, labels)
    if rgb is not None or depth is not None:
        if rgb is None or depth is None or rig is None:
            raise InputError("a real frame needs --rgb, --depth and --rig together", field="--rgb/--depth/--rig")
        from plantorv.io.rigfile import load_rig

        frames = [(rgb, depth)]
        if (after_rgb is None) != (after_depth is None):
            raise InputError("give --after-rgb and --after-depth together", field="--after-rgb/--after-depth")
        if after_rgb is not None and after_depth is not None:
            frames.append((after_rgb, after_depth))
        return FileSource(frames=frames, rig=load_rig(rig), labels=read_labels(labels))
    src = SimSource.from_spec(demo_scene or "trays", scale=scale)
    if labels is not None:
        src.labels = read_labels(labels)
    return src


def _run(instruction: str, opts: Any, source: Any, out: Path | None, config: dict[str, Any],
         started: float | None, t_enter: float) -> Any:
    from rich.console import Console

    from plantorv.cli.solve.loop import run_solve
    from plantorv.cli.solve.runfolder import RunFolder, default_run_dir
    from plantorv.errors import ExecutionError, PlantorvError

    console = Console(stderr=True, highlight=False)
    run = RunFolder.create(out or default_run_dir(), instruction, config)
    if started is not None:
        run.startup_s = round(started, 3)  # interpreter + imports before the command began
    t0 = time.perf_counter()

    def progress(step: str, message: str, ok: bool = True) -> None:
        mark = "[green]✓[/]" if ok else "[red]✗[/]"
        console.print(f"{mark} {step:<9} {message}", soft_wrap=True)

    try:
        with console.status("solving…"):
            result = run_solve(opts, run, source, progress)
    except PlantorvError as exc:
        run.finish("failed", exc.one_line())
        run.publish_latest() if run.attempt else None
        raise
    except KeyboardInterrupt:
        run.finish("interrupted", "interrupted by the user (Ctrl-C)")
        raise
    except BaseException as exc:
        run.finish("failed", f"{type(exc).__name__}: {exc}")
        raise
    run.publish_latest()
    run.finish(result.outcome, result.reason)
    total = time.perf_counter() - t0
    share = ""
    if run.startup_s is not None:
        share = f", start-up {run.startup_s:.2f} s ({100 * run.startup_s / (run.startup_s + total):.0f} %)"
    typer.echo(f"{result.outcome}: {instruction!r} in {run.attempt} attempt(s), {result.replans} replan(s), "
               f"{total:.1f} s{share} -> {run.root}")
    for atom, ok in result.verified.items():
        typer.echo(f"  {'✓' if ok else '✗'} {atom}")
    if not result.ok:
        raise ExecutionError(f"task not achieved: {result.reason}; see {run.root}")
    return result


def demo(
    name: str = typer.Argument("all", help="sort-trays, tower, colors, trays or all (the paper's three)."),
    out: Path = typer.Option(Path("runs/demo"), "--out", "-o", help="Folder for one run folder per demo."),
    scale: float = typer.Option(1.0, "--scale", help="Simulator camera resolution scale."),
    failures: bool = typer.Option(True, "--failures/--no-failures", help="Also run each with an injected grasp failure."),
) -> None:
    from plantorv.cli.config import load_config
    from plantorv.cli.solve.sources import SimSource
    from plantorv.errors import ExecutionError, InputError, PlantorvError

    names = list(PAPER_DEMOS) if name == "all" else [name]
    for n in names:
        if n not in DEMO_TASKS:
            raise InputError(f"unknown demo {n!r}; choose one of: {', '.join(DEMO_TASKS)}, all", field="name")
    cfg = load_config(None)
    results: list[tuple[str, str, str]] = []
    for n in names:
        for slip in ((0, 1) if failures else (0,)):
            label = n + (" + grasp failure" if slip else "")
            opts, _ = _options(cfg, DEMO_TASKS[n], "sim", False, True, None, None, None, None, None, None, None,
                               None, None, None, None, None, None, slip)
            typer.echo(f"== {label}: {DEMO_TASKS[n]}")
            try:
                res = _run(DEMO_TASKS[n], opts, SimSource.from_spec(n, scale=scale),
                           out / (n + ("-slip" if slip else "")), {**cfg.redacted(), "source": demo_source(n)},
                           None, time.perf_counter())
                results.append((label, res.outcome, f"{res.attempts} attempt(s), {res.replans} replan(s)"))
            except PlantorvError as exc:
                results.append((label, "failed", exc.one_line()))
    typer.echo("\nsummary:")
    for label, outcome, detail in results:
        typer.echo(f"  {outcome:<10} {label:<32} {detail}")
    bad = [r for r in results if r[1] != "verified"]
    if bad:
        raise ExecutionError(f"{len(bad)} of {len(results)} demo runs did not reach a verified goal: {bad[0][0]}")


def report(run_dir: Path = typer.Argument(..., help="A run folder written by `plantorv solve`.")) -> None:
    from plantorv.cli.solve.runfolder import load_run, report_text

    typer.echo(report_text(load_run(run_dir)))
