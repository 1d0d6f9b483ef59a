"""Where ``solve`` gets its frames: the simulator (default), image files, or a dataset folder.

A source is asked for a frame before every attempt: the first frame shows the task's initial state, each
later one the state after the robot acted (the closed loop). The simulator re-renders its changed world;
a real rig takes the next frame given on the command line (``--after-rgb/--after-depth``), and without
one the result cannot be verified.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from plantorv.errors import InputError
from plantorv.model.frame import RGBDFrame
from plantorv.sim.source import file_source

if TYPE_CHECKING:
    from plantorv.cli.solve.runfolder import RunFolder
    from plantorv.model.rig import RGBDRig
    from plantorv.sim.world import World


@dataclass(frozen=True)
class Capture:
    frame: RGBDFrame
    labels: list[str] | None
    source: str  # provenance string of the scene perceived from this frame


class FrameSource(Protocol):
    name: str

    @property
    def world(self) -> World | None: ...

    def capture(self, run: RunFolder, world_file: str = "world_before.json") -> Capture | None:
        """The next frame, or ``None`` when no further frame can be had (nothing to verify with).
        A simulator source saves the world it photographed as ``world_file`` in the attempt folder."""
        ...


def read_labels(path: str | Path | None) -> list[str] | None:
    if path is None:
        return None
    p = Path(path)
    if not p.is_file():
        raise InputError("label file not found", source=p, field="--labels")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"label file is not readable text: {exc}", source=p, field="--labels") from exc
    labels = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not labels:
        raise InputError("label file is empty; put one label per line", source=p, field="--labels")
    return labels


@dataclass
class SimSource:
    """The synthetic world, rendered through the sim rig each time a frame is needed."""

    sim_world: World
    rig: RGBDRig
    seed: int = 0
    labels: list[str] | None = None
    name: str = "sim"
    shots: int = 0
    initial: tuple[Path, Path] | None = None  # a rendered dataset frame to use as the first photo

    @classmethod
    def from_spec(cls, spec: str, scale: float = 1.0, seed: int = 0) -> SimSource:
        from plantorv.sim.rig import default_rig
        from plantorv.sim.scenes import load_world
        from plantorv.sim.source import as_sim_source

        source = as_sim_source(spec)
        world = load_world(source)
        return cls(sim_world=world, rig=default_rig(scale=scale), seed=seed, labels=list(world.labels) or None)

    @property
    def world(self) -> World:
        return self.sim_world

    def capture(self, run: RunFolder, world_file: str = "world_before.json") -> Capture:
        from plantorv.sim.render import RenderSettings, render

        # The scene's provenance points at a saved copy of the world as it was photographed, so the sim
        # robot (and anyone reading the run folder) can rebuild exactly this state.
        saved = run.path(world_file)
        self.sim_world.save(saved)
        self.shots += 1
        source = file_source(saved.resolve())
        if self.shots == 1 and self.initial is not None:
            from plantorv.io.framefile import load_frame

            return Capture(frame=load_frame(*self.initial, self.rig), labels=self.labels, source=source)
        result = render(self.sim_world, self.rig, RenderSettings(seed=self.seed + self.shots, aruco=False))
        frame = result.frame(self.rig, name=f"{self.sim_world.name}-{self.shots}")
        return Capture(frame=frame, labels=self.labels, source=source)


@dataclass
class FileSource:
    """Image files from a real (or recorded) rig: the initial frame and, optionally, frames after acting."""

    frames: list[tuple[Path, Path]]
    rig: RGBDRig
    labels: list[str] | None = None
    name: str = "files"
    taken: int = 0

    @property
    def world(self) -> World | None:
        return None

    def capture(self, run: RunFolder, world_file: str = "world_before.json") -> Capture | None:
        from plantorv.io.framefile import load_frame

        if self.taken >= len(self.frames):
            return None
        rgb, depth = self.frames[self.taken]
        self.taken += 1
        frame = load_frame(rgb, depth, self.rig)
        return Capture(frame=frame, labels=self.labels, source=f"{rgb}, {depth}")


def dataset_source(root: Path, index: int, labels: str | None) -> FileSource | SimSource:
    """Frame N of a dataset folder; a synthetic dataset (ground truth beside it) becomes a live sim source."""
    from plantorv.io.dataset import RIG_FILE, frame_paths
    from plantorv.io.rigfile import load_rig

    if not root.is_dir():
        raise InputError("dataset folder not found", source=root, field="--scene-dir")
    fp = frame_paths(root, index)
    for p in (fp.rgb, fp.depth):
        if not p.is_file():
            raise InputError(f"frame {index} is missing from the dataset", source=p)
    rig = load_rig(root / RIG_FILE)
    label_list = read_labels(labels if labels is not None else (root / "labels.txt" if (root / "labels.txt").is_file() else None))
    world = None
    if fp.ground_truth.is_file():
        from plantorv.sim.world import World

        world = World.load(fp.ground_truth)
    if world is not None:
        # A rendered dataset: keep acting on its world and re-render it after every move.
        return SimSource(sim_world=world, rig=rig, labels=label_list or (list(world.labels) or None),
                         initial=(fp.rgb, fp.depth))
    return FileSource(frames=[(fp.rgb, fp.depth)], rig=rig, labels=label_list)
