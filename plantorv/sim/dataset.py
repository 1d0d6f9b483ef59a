"""Write rendered worlds as a dataset in the public layout of :mod:`plantorv.io.dataset`.

Besides the per-frame rgb / depth / rgb_aruco / ground_truth files it writes ``rig.yaml`` (plantorv rig
layout), ``aruco.yaml`` (dictionary, marker side, world and base marker poses, per-frame marker id →
object map) and ``labels.txt`` (every label of every frame, one per line; each frame's own closed
label list is in its ground-truth file). Every file is written atomically.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from plantorv.errors import InputError
from plantorv.io.atomic import write_text_atomic
from plantorv.io.dataset import RIG_FILE, frame_paths
from plantorv.io.images import write_depth, write_rgb
from plantorv.logs import get_logger
from plantorv.model.rig import RGBDRig
from plantorv.sim.groundtruth import FrameTruth, ground_truth
from plantorv.sim.markers import BASE_MARKER_ID, DICTIONARY, WORLD_MARKER_ID
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import rig_to_yaml
from plantorv.sim.source import file_source
from plantorv.sim.world import World

ARUCO_FILE = "aruco.yaml"
LABELS_FILE = "labels.txt"
log = get_logger("sim")


@dataclass(frozen=True)
class WrittenFrame:
    index: int
    source: str
    truth: FrameTruth


def ensure_writable(out: str | Path) -> Path:
    """Create ``out`` if needed and prove a file can be written in it; a one-line error otherwise."""
    p = Path(out)
    if p.exists() and not p.is_dir():
        raise InputError("output path exists and is not a folder; give a folder for --out", source=out)
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".plantorv-probe-", dir=p)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write to the output folder ({exc.strerror or exc}); choose a writable --out", source=out) from exc
    return p


def frame_seed(seed: int, index: int) -> int:
    """Independent sensor-noise seed per frame, stable across runs."""
    return int(np.random.SeedSequence([seed & 0xFFFFFFFF, index]).generate_state(1)[0])


def render_dataset(
    out: str | Path,
    worlds: Iterable[tuple[World, str]],
    rig: RGBDRig,
    settings: RenderSettings,
    progress: Callable[[int, str], None] | None = None,
) -> list[WrittenFrame]:
    """Render each (world, source string) as frame 1, 2, ... into ``out``."""
    root = ensure_writable(out)
    written: list[WrittenFrame] = []
    for index, (world, source) in enumerate(worlds, start=1):
        frame_settings = settings.model_copy(update={"seed": frame_seed(settings.seed, index)})
        result = render(world, rig, frame_settings)
        truth = ground_truth(world, rig, result, frame_settings, frame=index, source=source)
        paths = frame_paths(root, index)
        write_rgb(paths.rgb, result.rgb)
        write_depth(paths.depth, result.depth)
        if result.rgb_aruco is not None:
            write_rgb(paths.rgb_aruco, result.rgb_aruco)
        write_text_atomic(paths.ground_truth, truth.model_dump_json(indent=1))
        written.append(WrittenFrame(index, source, truth))
        log.info("frame %d: %s (%d objects)", index, source, len(world))
        if progress is not None:
            progress(index, source)
    write_text_atomic(root / RIG_FILE, rig_to_yaml(rig))
    write_text_atomic(root / ARUCO_FILE, aruco_yaml(written, settings.marker_side_m))
    labels: dict[str, None] = {}
    for f in written:
        for label in f.truth.labels:
            labels.setdefault(label, None)
    write_text_atomic(root / LABELS_FILE, "".join(f"{label}\n" for label in labels))
    return written


def aruco_yaml(frames: list[WrittenFrame], marker_side_m: float) -> str:
    def pose(t: Any) -> dict[str, Any]:
        return {"rotation": [list(r) for r in t.rotation], "translation_m": list(t.translation_m)}

    first = frames[0].truth.markers if frames else ()
    fixed = {m.id: m for m in first if m.object_id is None}
    doc: dict[str, Any] = {
        "dictionary": DICTIONARY,
        "marker_side_m": marker_side_m,
        "sticker": "each marker sits on a white square one module (side/8) wider on every side",
        "world_marker_id": WORLD_MARKER_ID,
        "base_marker_id": BASE_MARKER_ID,
        "T_base_world_marker": pose(fixed[WORLD_MARKER_ID].T_base_marker) if WORLD_MARKER_ID in fixed else None,
        "T_base_base_marker": pose(fixed[BASE_MARKER_ID].T_base_marker) if BASE_MARKER_ID in fixed else None,
        "frames": {
            f.index: {
                "source": f.source,
                "markers": {
                    m.id: {"object_id": m.object_id, "name": m.name, "side_m": m.side_m}
                    for m in f.truth.markers
                    if m.object_id is not None
                },
            }
            for f in frames
        },
    }
    header = "# ArUco markers of a plantorv sim dataset; marker frames follow OpenCV (x right, y up, z out).\n"
    return header + yaml.safe_dump(doc, sort_keys=False)


def frame_source(root: str | Path, index: int) -> str | None:
    """The ``sim:...`` source of dataset frame ``index`` (for ``Scene.provenance.source``), or None when the
    folder has no ground truth for it (a real dataset). Falls back to ``sim:file:<gt file>``."""
    gt = frame_paths(root, index).ground_truth
    if not gt.is_file():
        return None
    try:
        import json

        src = json.loads(gt.read_text(encoding="utf-8")).get("source")
    except (OSError, ValueError, AttributeError):
        return None
    return str(src) if src else file_source(gt.resolve())
