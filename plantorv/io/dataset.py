"""The public dataset layout the paper's reference implementation reads, and plantorv writes::

    DIR/rgb/rgb_dataset_<N>.png            colour frames (N is 1-based)
    DIR/depth/depth_dataset_<N>.png        uint16 depth in mm, as the depth camera sees it
    DIR/rgb_aruco/rgb_dataset_aruco_<N>.png  the same frame with ArUco markers (evaluation only)
    DIR/ground_truth/gt_dataset_<N>.json   synthetic ground truth (sim only)
    DIR/rig.yaml                           the rig the frames were taken with

Frames are paired by the trailing number of the file name, never by their position in the folder.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from plantorv.errors import InputError

RIG_FILE = "rig.yaml"
_NUM = re.compile(r"_(\d+)\.[A-Za-z0-9]+$")


@dataclass(frozen=True, slots=True)
class FramePaths:
    index: int
    rgb: Path
    depth: Path
    rgb_aruco: Path
    ground_truth: Path


def frame_paths(root: str | Path, index: int) -> FramePaths:
    r = Path(root)
    return FramePaths(
        index=index,
        rgb=r / "rgb" / f"rgb_dataset_{index}.png",
        depth=r / "depth" / f"depth_dataset_{index}.png",
        rgb_aruco=r / "rgb_aruco" / f"rgb_dataset_aruco_{index}.png",
        ground_truth=r / "ground_truth" / f"gt_dataset_{index}.json",
    )


def frame_indices(root: str | Path) -> list[int]:
    """The frame numbers present in ``root/rgb``, sorted."""
    folder = Path(root) / "rgb"
    if not folder.is_dir():
        raise InputError("dataset folder has no rgb/ sub-folder", source=root)
    out = []
    for p in folder.iterdir():
        m = _NUM.search(p.name)
        if m and p.name.startswith("rgb_dataset_"):
            out.append(int(m.group(1)))
    return sorted(out)


def parse_frame_range(text: str) -> list[int]:
    """'1-104', '3', '1,5,7-9' → sorted frame numbers."""
    out: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if not m:
            raise InputError(f"bad frame range {text!r}; use forms like 1-104 or 1,5,7-9", field="--frames")
        a = int(m.group(1))
        b = int(m.group(2) or a)
        if b < a:
            raise InputError(f"bad frame range {part!r}: end before start", field="--frames")
        out.update(range(a, b + 1))
    return sorted(out)
