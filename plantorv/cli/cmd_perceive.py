"""``plantorv perceive``: one RGB-D frame → scene file + overlay PNG.

Input, in order of precedence: ``--rgb/--depth/--rig`` files; ``--scene-dir DIR --frame N`` (dataset
layout, rig from DIR/rig.yaml, labels from DIR/labels.txt when present); nothing = a synthetic demo scene
rendered by :mod:`plantorv.sim` (``--demo NAME``, default ``trays``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from plantorv.errors import InputError
from plantorv.sim.source import as_sim_source


def register(app: typer.Typer) -> None:
    app.command("perceive", help="Turn one RGB-D frame into a scene file (objects, tags, depths, grasp points).")(
        perceive
    )


def _check_depth(frame: Any, source: str) -> None:
    import numpy as np

    d = frame.depth
    ok = np.isfinite(d) & (d > 0) if d.dtype.kind == "f" else d > 0
    if not bool(np.any(ok)):
        raise InputError("no valid depth in the depth image (all zero or NaN); check the depth file", source=source)


def _backend_options(model_dir: Path | None, endpoint: str | None, model: str | None, api_key_env: str | None,
                     timeout: float | None, concurrency: int | None, cache_dir: Path | None, option: list[str]) -> Any:
    import math

    from plantorv.perception.base import BackendOptions

    extra: dict[str, str] = {}
    for item in option:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"bad --option {item!r}; write KEY=VALUE, e.g. --option points_per_side=16",
                             field="--option")
        extra[key.strip()] = value.strip()
    if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
        raise InputError(f"--timeout must be a positive number of seconds, got {timeout}", field="--timeout")
    if concurrency is not None and concurrency < 1:
        raise InputError(f"--concurrency must be at least 1, got {concurrency}", field="--concurrency")
    if api_key_env is not None and not api_key_env.strip():
        raise InputError("--api-key-env must name an environment variable", field="--api-key-env")
    kw: dict[str, Any] = {}
    if timeout is not None:
        kw["timeout_s"] = float(timeout)
    if concurrency is not None:
        kw["concurrency"] = int(concurrency)
    return BackendOptions(model_dir=model_dir, endpoint=endpoint, model=model, api_key_env=api_key_env,
                          cache_dir=cache_dir, extra=extra, **kw)


def parse_joints(text: str | None) -> tuple[float, ...] | None:
    """``--joints`` (six comma-separated angles in radians, base to wrist 3) for the robot keep-out."""
    if text is None:
        return None
    import math

    parts = [p.strip() for p in text.split(",")]
    try:
        q = tuple(float(p) for p in parts)
    except ValueError:
        q = ()
    if len(q) != 6 or not all(math.isfinite(v) for v in q):
        raise InputError(f"{text!r} is not six joint angles; give the UR3's joints in radians, base first, e.g. "
                         "3.14,-1.7,1.7,-1.57,-1.57,0", field="--joints")
    return q


def _demo_frame(name: str) -> tuple[Any, list[str], str]:
    from plantorv.model.frame import RGBDFrame
    from plantorv.sim.render import render
    from plantorv.sim.rig import default_rig
    from plantorv.sim.scenes import load_world

    source = as_sim_source(name)  # a demo name, or any sim: source (sim:random:<seed>, sim:file:<path>)
    world = load_world(source)
    rig = default_rig()
    result = render(world, rig)
    frame = RGBDFrame(rig=rig, rgb=result.rgb, depth=result.depth, name=world.name)
    return frame, world.labels, source


def perceive(
    rgb: Path = typer.Option(None, "--rgb", help="Colour image (PNG/JPEG)."),
    depth: Path = typer.Option(None, "--depth", help="Depth image (uint16 PNG in rig depth units, or .npy)."),
    rig: str = typer.Option(None, "--rig", help="Rig YAML file or preset name (e.g. femto-mega)."),
    labels: Path = typer.Option(None, "--labels", help="Closed label list, one per line."),
    scene_dir: Path = typer.Option(None, "--scene-dir", help="Dataset folder (rgb/, depth/, rig.yaml)."),
    frame_no: int = typer.Option(None, "--frame", help="Frame number in --scene-dir."),
    demo: str = typer.Option(None, "--demo", help="Synthetic scene when no files are given: a demo name or a sim: source (default trays)."),
    segmenter: str = typer.Option(None, "--segmenter", help="Segmentation backend (default geometric)."),
    annotator: str = typer.Option(None, "--annotator", help="Annotation backend (default heuristic)."),
    depth_source: str = typer.Option(None, "--depth-source", help="Depth source (default sensor)."),
    depth_method: str = typer.Option("mask-median", "--depth-method", help="mask-median or bbox-center."),
    model_dir: Path = typer.Option(None, "--model-dir", help="Folder with ONNX model files."),
    endpoint: str = typer.Option(None, "--endpoint", help="Base URL of an HTTP backend (VLM, segmentation server)."),
    model: str = typer.Option(None, "--model", help="Model name at the endpoint."),
    api_key_env: str = typer.Option(None, "--api-key-env", help="Environment variable holding the endpoint's API key."),
    timeout: float = typer.Option(None, "--timeout", help="HTTP timeout per request in seconds (default 60)."),
    concurrency: int = typer.Option(None, "--concurrency", help="Parallel HTTP requests (default 4)."),
    cache_dir: Path = typer.Option(None, "--cache-dir", help="Folder caching backend answers between runs."),
    option: list[str] = typer.Option(None, "--option", help="Backend option KEY=VALUE (repeatable)."),
    output: Path = typer.Option(Path("scene.json"), "-o", "--output", help="Scene file to write."),
    overlay: Path = typer.Option(None, "--overlay", help="Overlay PNG (default: <output>_overlay.png)."),
    joints: str = typer.Option(None, "--joints", help="The arm's six joint angles (rad): its links are kept out "
                               "of the objects (needs T_base_camera in the rig)."),
) -> None:
    from plantorv import registry
    from plantorv.errors import EndpointError, PerceptionError
    from plantorv.perception.grounding import DEPTH_METHODS

    opts = _backend_options(model_dir, endpoint, model, api_key_env, timeout, concurrency, cache_dir, option or [])
    q = parse_joints(joints)
    names = {"segmenter": segmenter, "annotator": annotator, "depth": depth_source}
    chosen = {k: v if v is not None else registry.default_name(k) for k, v in names.items()}
    for kind, name in chosen.items():
        registry.get_spec(kind, name)  # unknown names fail before any image is read
    if depth_method not in DEPTH_METHODS:
        raise InputError(f"unknown depth method {depth_method!r}; choose one of {', '.join(DEPTH_METHODS)}",
                         field="--depth-method")

    from plantorv.io.framefile import load_frame
    from plantorv.io.rigfile import load_rig
    from plantorv.perception.labels import read_labels

    label_list: list[str] | None = read_labels(labels) if labels is not None else None
    files = [x is not None for x in (rgb, depth, rig)]
    if any(files):
        if not all(files):
            raise InputError("give --rgb, --depth and --rig together (or --scene-dir DIR --frame N, or nothing "
                             "for the synthetic demo)")
        frame = load_frame(rgb, depth, load_rig(rig))
        source, depth_name = f"{rgb},{depth}", str(depth)
    elif scene_dir is not None:
        from plantorv.io.dataset import RIG_FILE, frame_paths

        if frame_no is None:
            raise InputError("--scene-dir needs --frame N", field="--frame")
        paths = frame_paths(scene_dir, frame_no)
        frame = load_frame(paths.rgb, paths.depth, load_rig(Path(scene_dir) / RIG_FILE))
        lab_file = Path(scene_dir) / "labels.txt"
        if label_list is None and lab_file.is_file():
            label_list = read_labels(lab_file)
        source, depth_name = f"{paths.rgb},{paths.depth}", str(paths.depth)
    else:
        frame, world_labels, source = _demo_frame(demo or "trays")
        depth_name = source
        if label_list is None:
            label_list = world_labels
    _check_depth(frame, depth_name)

    from plantorv.io.images import write_rgb
    from plantorv.io.scenefile import save_scene
    from plantorv.perception.keepout import KeepOut
    from plantorv.perception.overlay import draw_overlay
    from plantorv.perception.pipeline import perceive as run_pipeline

    try:
        scene = run_pipeline(frame, segmenter=chosen["segmenter"], annotator=chosen["annotator"],
                             depth_source=chosen["depth"], depth_method=depth_method, labels=label_list,
                             options=opts, source=source, keepout=KeepOut(joints_rad=q) if q is not None else None)
    except EndpointError:
        raise  # names the endpoint and what it answered; the input files are not the problem
    except PerceptionError as exc:
        raise PerceptionError(f"{depth_name}: {exc}") from exc
    overlay_path = overlay if overlay is not None else output.with_name(f"{output.stem}_overlay.png")
    picture = draw_overlay(frame.rgb, scene)  # drawn before anything is written
    save_scene(scene, output)
    write_rgb(overlay_path, picture)
    typer.echo(scene.summary())
    typer.echo(f"wrote {output} and {overlay_path}")
