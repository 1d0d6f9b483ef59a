"""Named tabletop scenes for the knowledge tests, with the relations each must produce.

Run ``python tests/knowledge/knowledge_catalogue.py`` to rewrite the JSON fixtures in
``tests/knowledge/scenes/``; ``test_knowledge_catalogue.py`` checks they are current. Geometry: base
frame in metres, table top at z = 0, an object's position is the centre of its box (bottom = surface
it rests on), trays 5 mm floors.
"""

from __future__ import annotations

import json
import math
import sys
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from plantorv.model.scene import Scene
    from plantorv.model.symbolic import SymbolicState

HERE = Path(__file__).parent
SCENES = HERE / "scenes"


@cache
def scene_state(name: str) -> SymbolicState:
    """The symbolic state of fixture scene ``name`` (``scenes/<name>.json``), built once per session."""
    from plantorv.io.scenefile import load_scene
    from plantorv.knowledge.facts import build_state

    return build_state(load_scene(SCENES / f"{name}.json"))

TRAY = (0.20, 0.15, 0.05)
BLOCK = (0.04, 0.04, 0.04)
FLOOR = 0.005


def obj(oid: str, tag: str, xy: tuple[float, float], bottom: float, size: tuple[float, float, float],
        *, color: str | None = None, shape: str | None = None, spread: float | None = 2.0,
        confidence: float = 0.9, description: str = "") -> dict[str, Any]:
    return {
        "id": oid, "tag": tag, "description": description,
        "attributes": {"color": color, "shape": shape},
        "bbox": [100, 100, 40, 40], "centroid_px": [120.0, 120.0],
        "depth_mm": 700.0, "depth_method": "ground-truth", "depth_spread_mm": spread,
        "position_camera_m": [xy[0], xy[1], 0.7],
        "position_base_m": [xy[0], xy[1], bottom + size[2] / 2.0],
        "size_m": list(size), "confidence": confidence,
    }


def tray(oid: str, color: str, xy: tuple[float, float]) -> dict[str, Any]:
    return obj(oid, f"{color} tray", xy, 0.0, TRAY, color=color, shape="tray")


def block(oid: str, color: str, xy: tuple[float, float], bottom: float = 0.0, **kw: Any) -> dict[str, Any]:
    return obj(oid, f"{color} block", xy, bottom, kw.pop("size", BLOCK), color=color, shape="block", **kw)


def scene(objects: list[dict[str, Any]], **extra: Any) -> dict[str, Any]:
    return {"image_size": {"width": 640, "height": 480}, "objects": objects, **extra}


def _tilted() -> dict[str, Any]:
    """Camera-frame-only: camera 0.7 m above the table, pitched 35° from straight down."""
    a = math.radians(35.0)
    # camera axes in table coordinates: x along table x; z (optical axis) tilted from -z towards +y
    z_cam = np.array([0.0, math.sin(a), -math.cos(a)])
    x_cam = np.array([1.0, 0.0, 0.0])
    y_cam = np.cross(z_cam, x_cam)
    R_table_cam = np.column_stack([x_cam, y_cam, z_cam])  # noqa: N806
    origin = np.array([0.0, -0.35, 0.7])

    def cam(p: tuple[float, float, float]) -> list[float]:
        return [float(v) for v in R_table_cam.T @ (np.asarray(p) - origin)]

    n_cam = R_table_cam.T @ np.array([0.0, 0.0, 1.0])
    d = -float(n_cam @ np.asarray(cam((0.0, 0.0, 0.0))))
    objs = [
        tray("t1", "red", (0.0, 0.10)),
        block("b1", "green", (0.0, 0.10), FLOOR),
        block("b2", "blue", (0.15, 0.0)),
        block("b3", "yellow", (0.15, 0.0), 0.04),
    ]
    for o in objs:
        p = o["position_base_m"]
        o["position_camera_m"] = cam((p[0], p[1], p[2]))
        o["position_base_m"] = None
    return scene(objs, support_plane={"normal": [float(v) for v in n_cam], "d": d})


def catalogue() -> dict[str, dict[str, Any]]:
    """name → {"scene": scene dict, "expect": {predicate: [args, ...]}, "absent": [...]}"""
    return {
        "block_in_tray": {
            "scene": scene([
                tray("t1", "blue", (0.30, -0.15)), tray("t2", "red", (0.30, 0.15)),
                block("b1", "red", (0.31, -0.14), FLOOR), block("b2", "yellow", (0.20, 0.0)),
            ]),
            "expect": {
                "in": [["red_block", "blue_tray"]], "on_table": [["yellow_block"]],
                "clear": [["red_block"], ["yellow_block"]], "matching": [["red_block", "red_tray"]],
                "graspable": [["red_block"], ["yellow_block"]],
            },
            "absent": {"inconsistent": None, "in": [["yellow_block", "blue_tray"]]},
        },
        "stack_of_3": {
            "scene": scene([
                block("b1", "red", (0.30, 0.0)), block("b2", "blue", (0.302, 0.003), 0.04),
                block("b3", "yellow", (0.298, -0.002), 0.08),
            ]),
            "expect": {
                "on_table": [["red_block"]], "on": [["blue_block", "red_block"], ["yellow_block", "blue_block"]],
                "clear": [["yellow_block"]],
            },
            "absent": {"clear": [["red_block"], ["blue_block"]], "on": [["yellow_block", "red_block"]],
                       "inconsistent": None},
        },
        "between_trays": {
            "scene": scene([
                tray("t1", "red", (0.30, -0.20)), tray("t2", "blue", (0.30, 0.20)),
                block("b1", "orange", (0.30, 0.01)), block("b2", "green", (0.10, 0.30)),
            ]),
            "expect": {
                "at_region": [["orange_block", "between_blue_tray_red_tray"]],
                "between": [["orange_block", "blue_tray", "red_tray"]],
                "on_table": [["orange_block"], ["green_block"]],
            },
            "absent": {"at_region": [["green_block", "between_blue_tray_red_tray"]], "inconsistent": None},
        },
        "two_red_blocks": {
            "scene": scene([
                tray("t1", "red", (0.30, 0.15)), block("b1", "red", (0.20, 0.0)), block("b2", "red", (0.25, -0.1)),
                obj("x1", "big box", (0.1, -0.3), 0.0, (0.12, 0.12, 0.10), color="brown", shape="box"),
                block("b3", "blue", (0.35, 0.0), spread=40.0),
                block("b4", "green", (0.9, 0.0)),
            ]),
            "expect": {
                "on_table": [["red_block_1"], ["red_block_2"], ["big_box"], ["blue_block"], ["green_block"]],
                "matching": [["red_block_1", "red_tray"], ["red_block_2", "red_tray"]],
                "graspable": [["red_block_1"], ["red_block_2"]],
            },
            # big_box is too wide for the 2F-85, blue_block's depth is uncertain, green_block out of reach
            "absent": {"graspable": [["big_box"], ["blue_block"], ["green_block"]], "inconsistent": None},
        },
        "tilted_camera": {
            "scene": _tilted(),
            "expect": {
                "in": [["green_block", "red_tray"]], "on_table": [["blue_block"]],
                "on": [["yellow_block", "blue_block"]], "clear": [["green_block"], ["yellow_block"]],
            },
            "absent": {"inconsistent": None},
        },
        "inconsistent": {
            "scene": scene([
                tray("t1", "red", (0.30, 0.0)),
                # straddles the tray's wall at table height
                block("b1", "blue", (0.30, 0.075), size=(0.06, 0.08, 0.04)),
                # floats 60 mm above the table
                block("b2", "green", (0.10, -0.25), 0.06),
                # sunk 40 mm into the table
                block("b3", "yellow", (0.20, 0.25), -0.04),
            ]),
            "expect": {
                "inconsistent": [["blue_block", "in_tray_and_on_table"], ["green_block", "unsupported"],
                                 ["yellow_block", "below_table"]],
            },
            "absent": {"in": [["blue_block", "red_tray"]]},
        },
    }


def paper_scenes() -> dict[str, dict[str, Any]]:
    """The three robot-demo set-ups of the paper (plus a yellow block with no tray in "colors")."""
    return {
        "paper_tower": scene([
            tray("t1", "red", (0.30, -0.15)), tray("t2", "blue", (0.30, 0.15)),
            block("b1", "yellow", (0.28, -0.16), FLOOR), block("b2", "orange", (0.33, -0.13), FLOOR),
            block("b3", "red", (0.30, 0.0)),
        ]),
        "paper_sort": scene([
            tray("t1", "blue", (0.30, -0.15)), tray("t2", "red", (0.30, 0.15)),
            obj("o1", "orange box", (0.30, -0.15), FLOOR, (0.05, 0.05, 0.05), color="orange", shape="box"),
            obj("o2", "measuring tape", (0.15, 0.0), 0.0, (0.06, 0.06, 0.03), color="yellow"),
            obj("o3", "black charger", (0.20, 0.05), 0.0, (0.05, 0.03, 0.03), color="black"),
            obj("o4", "black power adapter", (0.20, -0.05), 0.0, (0.06, 0.04, 0.03), color="black"),
        ]),
        "paper_colors": scene([
            tray("t1", "blue", (0.30, -0.15)), tray("t2", "red", (0.30, 0.15)),
            block("b1", "blue", (0.20, 0.0)), block("b2", "blue", (0.15, 0.10)),
            block("b3", "red", (0.15, -0.10)), block("b4", "red", (0.25, 0.05)),
            block("b5", "yellow", (0.10, 0.0)),
        ]),
    }


def render(data: dict[str, Any]) -> str:
    return json.dumps(data, indent=1) + "\n"


def write_all() -> list[Path]:
    SCENES.mkdir(exist_ok=True)
    out = []
    named = {**{k: v["scene"] for k, v in catalogue().items()}, **paper_scenes()}
    for name, data in named.items():
        p = SCENES / f"{name}.json"
        p.write_text(render(data), encoding="utf-8")
        out.append(p)
    return out


if __name__ == "__main__":
    for p in write_all():
        sys.stdout.write(f"{p}\n")


def full_trays_scene() -> Scene:
    """The trays demo with a wider blue block (60 mm) in the middle of the red tray: no spot is left there
    for another 40 mm block and the fingers, by execution's own tray search."""
    from plantorv.sim.scene import scene_from_world
    from plantorv.sim.scenes import demo_world, make_object

    w = demo_world("trays")
    w.remove(next(o.id for o in w.placed if o.support == "red_tray"))
    w.add(make_object(w, "Blue block", "block", "blue", (0.06, 0.06, 0.04), oid="blue_block_2"), 0.31, 0.21, math.radians(8))
    return scene_from_world(w, "sim:demo:trays")
