"""``plantorv bt`` (plan → behaviour tree export), ``plantorv execute`` and ``plantorv calibrate``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    app.command("bt", help="Compile a plan into a behaviour tree and print or export it.")(bt)
    app.command("execute", help="Execute a plan on a robot: sim (default), mock[:FAULT] or ur3://HOST.")(execute)
    app.command("calibrate", help="Write T_base_camera into a rig file from ArUco marker observations.")(calibrate)


def bt(
    plan_file: Path = typer.Argument(..., help="Plan JSON (from `plantorv plan`)."),
    fmt: str = typer.Option("unicode", "--format", "-f", help="unicode, ascii, dot, xml (BehaviorTree.CPP v4), png, svg."),
    out: Path = typer.Option(None, "-o", "--out", help="Write to this file instead of stdout."),
) -> None:
    from plantorv.errors import InputError
    from plantorv.execution.compiler import compile_plan
    from plantorv.execution.export import FORMATS, export, write_export
    from plantorv.execution.inputs import load_plan

    if fmt not in FORMATS:
        raise InputError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}", field="--format")
    if fmt in ("png", "svg") and out is None:
        raise InputError(f"--format {fmt} is binary; give -o FILE", field="--out")
    compiled = compile_plan(load_plan(plan_file))
    data = export(compiled.root, fmt)
    if out is not None:
        write_export(data, out)
        typer.echo(f"wrote {out} ({fmt}, {len(compiled.plan.actions)} actions)")
    else:
        assert isinstance(data, str)
        typer.echo(data.rstrip("\n"))


def execute(
    plan_file: Path = typer.Argument(..., help="Plan JSON (from `plantorv plan`)."),
    robot: str = typer.Option("sim", "--robot", "-r", help="sim, mock[:FAULT] or ur3://HOST."),
    scene_file: Path = typer.Option(None, "--scene", help="Scene JSON the plan was made for (default: the plan's scene_file)."),
    run: bool = typer.Option(False, "--execute", help="Really move a ur3 (the default for ur3 is a dry run)."),
    yes: bool = typer.Option(False, "--yes", "-y", help="Do not ask for confirmation before moving a real robot."),
    dry: bool = typer.Option(False, "--dry-run", help="Only print every target pose (any robot)."),
    speed: float = typer.Option(0.1, "--speed", help="Tool speed in m/s (clamped to the safety limit)."),
    world_file: Path = typer.Option(None, "--world", help="sim: start from this world JSON instead of the scene's source."),
    world_out: Path = typer.Option(None, "--world-out", help="sim: save the final world here (JSON) for re-rendering."),
    report_out: Path = typer.Option(None, "--report", help="Write the execution report (JSON) here."),
    live: bool = typer.Option(False, "--live", help="Print the tree with its status whenever a node changes."),
) -> None:
    import json

    from plantorv.errors import ExecutionError, InputError, SafetyError
    from plantorv.execution.arms import plan_arms
    from plantorv.execution.export import text_tree
    from plantorv.execution.inputs import (
        check_plan_matches_scene,
        load_plan,
        load_plan_scene,
        make_robot,
        scene_path_for,
        world_for_scene,
    )
    from plantorv.execution.runner import check_reachable, dry_run, execute_plan
    from plantorv.io.atomic import write_text_atomic

    if not (speed > 0):
        raise InputError(f"--speed must be positive, got {speed}", field="--speed")
    plan = load_plan(plan_file)
    if plan.user_pddl is not None:
        raise ExecutionError(f"{plan_file} is a plan for the user's domain {plan.domain!r}: plantorv executes only "
                             "plans it made from a scene (plantorv plan SCENE ...)")
    scene_path = scene_path_for(plan, plan_file, scene_file)
    if scene_path is None:
        raise InputError("the plan names no scene file; pass --scene scene.json", field="--scene")
    from plantorv.perception.footprints import complete_footprints

    scene = complete_footprints(load_plan_scene(scene_path))  # turns from masks where the scene has none
    check_plan_matches_scene(plan, scene, plan_file, scene_path)
    is_real = robot.startswith("ur3")
    if dry or (is_real and not run):
        problems: list[str] = []
        for action, prims in dry_run(plan, scene):
            typer.echo(f"a{action.index} {action.label()} @{action.arm or 'arm1'}")
            for p in prims:
                typer.echo("  " + p.describe().replace("\n", "\n  "))
            problems += [f"a{action.index}: {why}" for why in check_reachable(prims)]
        for why in problems:
            typer.echo(f"REFUSED {why}")
        if problems:
            raise SafetyError(f"{len(problems)} target pose(s) would be refused, first: {problems[0]}")
        if is_real and not dry:
            typer.echo("dry run: nothing was sent; add --execute to move the robot")
        return
    if is_real and not plan.validated:
        raise ExecutionError("the plan was not validated by a plan validator; re-run `plantorv plan` before moving a real robot")
    if is_real and not yes:
        if not sys.stdin.isatty():
            raise ExecutionError("refusing to move a real robot without confirmation: no terminal to ask on; pass --yes")
        if not typer.confirm(f"Move the robot at {robot} through {len(plan.actions)} actions?", default=False):
            raise ExecutionError("not confirmed; nothing was sent")
    world = world_for_scene(scene, world_file) if robot == "sim" else None
    if world is not None:
        from plantorv.execution.arms import sim_robots

        bots = sim_robots(plan, world)  # one simulated UR3 per arm of the plan
    else:
        bots = {plan_arms(plan)[0]: make_robot(robot)}
    last: list[str] = [""]

    def show(compiled: object, tick: int) -> None:
        text = text_tree(compiled.root)  # type: ignore[attr-defined]
        if text != last[0]:
            last[0] = text
            typer.echo(f"-- tick {tick}\n{text}")

    try:
        report = execute_plan(plan, scene, bots, speed=speed, on_tick=show if live else None)
    finally:
        for bot in bots.values():
            bot.close()
        if world is not None and world_out is not None:
            world.save(world_out)
    typer.echo(report.summary())
    if report_out is not None:
        data = {
            "success": report.success, "goal_reached": report.goal_reached, "ticks": report.ticks,
            "duration_s": report.duration_s, "commands": report.commands,
            "final_atoms": sorted(str(a) for a in report.final_atoms),
            "actions": [{"index": r.index, "label": r.label, "arm": r.arm, "status": r.status, "reason": r.reason} for r in report.actions],
        }
        write_text_atomic(report_out, json.dumps(data, indent=2))
    if not report.success:
        f = report.failed_action
        where = f"action a{f.index} {f.label}" if f else "the plan"
        raise ExecutionError(f"{where} failed: {report.reason or 'unknown reason'}; the robot was stopped")


def _floats(text: str, n: tuple[int, ...], option: str) -> list[float]:
    from plantorv.errors import InputError

    try:
        values = [float(v) for v in text.replace(" ", "").split(",") if v]
    except ValueError:
        values = []
    if len(values) not in n:
        raise InputError(f"expected {' or '.join(map(str, n))} comma-separated numbers, got {text!r}", field=option)
    return values


DEFAULT_MARKER_SIZE_M = 0.05


def _warn(message: str) -> None:
    typer.echo(f"plantorv: warning: {message}", err=True)


def calibrate(
    rig_file: Path = typer.Argument(..., help="plantorv rig YAML to update (T_base_camera)."),
    image: Path = typer.Option(None, "--image", help="(a) Colour image showing the marker on the robot base."),
    marker_offset: str = typer.Option(None, "--marker-offset", help="(a) T_base_marker as x,y,z[,yaw_deg]: the marker flat, face "
                                      "up, its centre at x,y,z (m) in the base frame, turned yaw_deg about base z from base x to the "
                                      "marker's x axis (OpenCV's marker frame: x right, y up on the printed face, z out of it, as in "
                                      "a dataset's aruco.yaml); or 'dataset' for the T_base_base_marker of the image's aruco.yaml."),
    depth: Path = typer.Option(None, "--depth", help="(a) Depth image of the same view: checks the marker size by distance."),
    observations: Path = typer.Option(None, "--observations", help="(b) JSON list of {image, T_base_tcp_ur} (marker on the gripper)."),
    marker_size: float = typer.Option(None, "--marker-size", help="Marker side in metres (black square); default: the dataset's "
                                      "aruco.yaml beside the image, else 0.05."),
    marker_id: int = typer.Option(2, "--marker-id", help="ArUco id."),
    dictionary: str = typer.Option("DICT_6X6_250", "--dictionary", help="ArUco dictionary."),
    method: str = typer.Option("park", "--method", help="(b) Hand-eye method: tsai, park, horaud, andreff, daniilidis."),
    out: Path = typer.Option(None, "-o", "--out", help="Write the updated rig here (default: update RIG_FILE in place)."),
) -> None:
    import json
    import math

    import numpy as np

    from plantorv.errors import InputError
    from plantorv.execution import calibration as cal
    from plantorv.execution import calibration_checks as checks
    from plantorv.execution.poses import TcpPose
    from plantorv.io.images import read_rgb
    from plantorv.io.rigfile import load_rig
    from plantorv.model.transform import Transform

    if marker_size is not None and not (marker_size > 0):
        raise InputError(f"--marker-size must be positive, got {marker_size}", field="--marker-size")
    rig = load_rig(rig_file)
    if (image is None) == (observations is None):
        raise InputError("give either --image with --marker-offset (marker on the base) or --observations (marker on the gripper)")
    dataset = checks.dataset_markers(image if image is not None else observations)
    side = marker_size or (dataset.side_m if dataset is not None and dataset.side_m else None)
    assumed = [] if side is not None else [f"assumed a {DEFAULT_MARKER_SIZE_M:g} m marker (no --marker-size, no aruco.yaml "
                                           "beside the image): measure its black square and pass --marker-size"]
    side = side or DEFAULT_MARKER_SIZE_M
    if marker_size is None and dataset is not None and dataset.side_m:
        typer.echo(f"marker size {side:g} m from {dataset.path}")
    warnings = checks.size_warnings(side, dataset, None) if marker_size is not None else []
    if image is not None:
        if marker_offset is None:
            raise InputError("--image needs --marker-offset x,y,z[,yaw_deg] (where the marker sits on the base)", field="--marker-offset")
        if marker_offset.strip() == "dataset":
            if dataset is None or dataset.T_base_base_marker is None:
                raise InputError("--marker-offset dataset needs an aruco.yaml with T_base_base_marker beside the image",
                                 field="--marker-offset")
            t_base_marker = dataset.T_base_base_marker
        else:
            v = _floats(marker_offset, (3, 4), "--marker-offset")
            yaw = math.radians(v[3]) if len(v) == 4 else 0.0
            # Marker flat and face up: its z axis is base z; yaw turns it about that axis.
            c, s = math.cos(yaw), math.sin(yaw)
            t_base_marker = Transform.from_rt(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array(v[:3]))
        rgb = read_rgb(image)
        result = cal.from_base_marker(rgb, rig.color, t_base_marker, side, marker_id, dictionary, str(image))
        if depth is not None:
            from plantorv.io.framefile import load_frame
            from plantorv.perception.registration import register_depth

            corners = cal.detect(rgb, dictionary, marker_id, str(image))
            t_camera_marker, _ = cal.marker_pose(corners, side, rig.color)
            implied = checks.depth_implied_side(corners, t_camera_marker, side, register_depth(load_frame(image, depth, rig).depth_m(), rig))
            warnings = checks.size_warnings(side, dataset if marker_size is not None else None, implied)
    else:
        try:
            items = json.loads(observations.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError("observations file not found", source=observations) from None
        except (OSError, json.JSONDecodeError) as exc:
            raise InputError(f"cannot read observations: {exc}", source=observations) from exc
        if not isinstance(items, list):
            raise InputError("expected a JSON list of {image, T_base_tcp_ur}", source=observations)
        images, poses, names = [], [], []
        for i, item in enumerate(items):
            if not isinstance(item, dict) or "image" not in item or "T_base_tcp_ur" not in item:
                raise InputError("each observation needs 'image' and 'T_base_tcp_ur' ([x, y, z, rx, ry, rz])", source=observations, field=f"[{i}]")
            path = Path(item["image"])
            path = path if path.is_absolute() else observations.parent / path
            try:
                poses.append(TcpPose(T_base_tcp_ur=tuple(float(x) for x in item["T_base_tcp_ur"])))  # type: ignore[arg-type]
            except (ValueError, TypeError) as exc:
                raise InputError(f"T_base_tcp_ur must be 6 numbers: {exc}", source=observations, field=f"[{i}]") from exc
            images.append(read_rgb(path))
            names.append(str(path))
        result = cal.eye_to_hand_from_images(images, poses, rig.color, side, marker_id, dictionary, method, names)
    residual_px = result.residual_value if result.method == "base-marker" else None
    for w in assumed + warnings + checks.pose_warnings(result.T_base_camera, residual_px):
        _warn(w)
    written = cal.write_T_base_camera(rig_file, result.T_base_camera, out)
    t = result.T_base_camera.t
    typer.echo(f"T_base_camera ({result.method}, {result.observations} observation(s)): "
               f"t = [{t[0]:+.4f}, {t[1]:+.4f}, {t[2]:+.4f}] m; residual {result.residual}")
    typer.echo(f"wrote {written}")
