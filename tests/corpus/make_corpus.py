"""Generate the bad-input corpus: every file the product reads, broken in one way each.

Run ``python tests/corpus/make_corpus.py OUT`` to write the corpus into OUT (default
``tests/corpus/generated``) and print the cases; the reliability tests call :func:`build` into a
temporary folder. Nothing binary is checked in: every broken file is derived here from a small valid
base (a rendered demo frame, its scene file and a plan) made through the real CLI.

A :class:`Case` is one CLI invocation that must fail cleanly: exit 2, one ``plantorv: error:`` line
naming ``needle`` (the input at fault), no traceback, none of ``outputs`` written, no robot command.
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

INSTRUCTION = "put blocks in matching trays"


@dataclass(frozen=True)
class Case:
    id: str
    category: str
    argv: tuple[str, ...]
    needle: str  # must appear in the error line: the input that is wrong
    outputs: tuple[str, ...] = ()  # files/folders that must not exist afterwards
    robot: bool = False  # execution could be reached (the mock robot is used)
    notes: str = ""
    extra: dict[str, Any] = field(default_factory=dict)


def _cli(*argv: str) -> None:
    from plantorv.cli.app import run

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = run(list(argv))
    if code != 0:
        raise RuntimeError(f"corpus base step failed: plantorv {' '.join(argv)}: {err.getvalue().strip()}")


def make_base(root: Path) -> dict[str, Path]:
    """A valid small frame, rig, scene file, label file and plans, made through the real CLI."""
    base = root / "base"
    ds = base / "ds"
    _cli("sim", "render", "-o", str(ds), "--scale", "0.25", "--no-noise")
    scene = base / "scene.json"
    _cli("perceive", "--scene-dir", str(ds), "--frame", "1", "-o", str(scene), "--overlay", str(base / "ov.png"))
    plan = base / "plan.json"
    _cli("plan", str(scene), INSTRUCTION, "-o", str(plan), "--timeout", "30")
    tower_plan = base / "tower_plan.json"
    _cli("plan", "sim:demo:tower", "stack the blocks", "-o", str(tower_plan), "--timeout", "30")
    return {"ds": ds, "rgb": ds / "rgb" / "rgb_dataset_1.png", "depth": ds / "depth" / "depth_dataset_1.png",
            "rig": ds / "rig.yaml", "labels": ds / "labels.txt", "scene": scene, "plan": plan,
            "tower_plan": tower_plan}


def _write(path: Path, data: bytes | str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        path.write_text(data, encoding="utf-8")
    else:
        path.write_bytes(data)
    return path


def _png(path: Path, image: np.ndarray) -> Path:
    ok, buf = cv2.imencode(".png", image)
    assert ok
    return _write(path, buf.tobytes())


def build(root: str | Path) -> list[Case]:
    root = Path(root)
    b = make_base(root)
    c = root / "cases"
    out = root / "out"  # every output a case names lives here and must stay absent
    out.mkdir(parents=True, exist_ok=True)
    rgb_bytes, depth_bytes = b["rgb"].read_bytes(), b["depth"].read_bytes()
    rgb = np.asarray(cv2.imread(str(b["rgb"]), cv2.IMREAD_COLOR))
    depth = np.asarray(cv2.imread(str(b["depth"]), cv2.IMREAD_UNCHANGED))
    rig = yaml.safe_load(b["rig"].read_text())
    cases: list[Case] = []

    def perceive(cid: str, cat: str, needle: str, *, rgb_p: Path | None = None, depth_p: Path | None = None,
                 rig_p: Path | str | None = None, extra: tuple[str, ...] = ()) -> None:
        o = out / f"{cid}.json"
        argv = ("perceive", "--rgb", str(rgb_p or b["rgb"]), "--depth", str(depth_p or b["depth"]),
                "--rig", str(rig_p or b["rig"]), *extra, "-o", str(o), "--overlay", str(out / f"{cid}_ov.png"))
        cases.append(Case(cid, cat, argv, needle, (str(o), str(out / f"{cid}_ov.png"))))

    # -- images -----------------------------------------------------------------------------------
    p = _write(c / "rgb_truncated.png", rgb_bytes[: len(rgb_bytes) // 3])
    perceive("rgb-truncated-png", "image", p.name, rgb_p=p)
    p = _write(c / "rgb_text.png", "this is not an image\n")
    perceive("rgb-not-an-image", "image", p.name, rgb_p=p)
    ok, jpg = cv2.imencode(".jpg", rgb)
    p = _write(c / "rgb_truncated.jpg", jpg.tobytes()[: len(jpg) // 4])
    perceive("rgb-truncated-jpeg", "image", p.name, rgb_p=p)
    p = _write(c / "rgb_empty.png", b"")
    perceive("rgb-zero-bytes", "image", p.name, rgb_p=p)
    perceive("rgb-missing", "image", "rgb_missing.png", rgb_p=c / "rgb_missing.png")
    p = _png(c / "rgb_wrong_size.png", cv2.resize(rgb, (rgb.shape[1] // 2, rgb.shape[0] // 2)))
    perceive("rgb-size-contradicts-rig", "image", p.name, rgb_p=p)
    p = _png(c / "depth_8bit.png", (depth // 8).astype(np.uint8))
    perceive("depth-8bit", "depth", p.name, depth_p=p)
    p = c / "depth_float.npy"
    np.save(p, depth.astype(np.float32) / 1000.0)
    perceive("depth-float-metres", "depth", p.name, depth_p=p)
    p = _png(c / "depth_zero.png", np.zeros_like(depth))
    perceive("depth-all-zero", "depth", p.name, depth_p=p)
    p = c / "depth_nan.npy"
    np.save(p, np.full(depth.shape, np.nan, dtype=np.float32))
    perceive("depth-all-nan", "depth", p.name, depth_p=p)
    p = _png(c / "depth_wrong_size.png", cv2.resize(depth, (depth.shape[1] + 16, depth.shape[0]), interpolation=cv2.INTER_NEAREST))
    perceive("depth-size-contradicts-rig", "depth", p.name, depth_p=p)
    p = _write(c / "depth_truncated.png", depth_bytes[: len(depth_bytes) // 2])
    perceive("depth-truncated-png", "depth", p.name, depth_p=p)
    p = _png(c / "depth_3ch.png", np.dstack([depth] * 3))
    perceive("depth-three-channels", "depth", p.name, depth_p=p)

    # -- rig files --------------------------------------------------------------------------------
    def rig_case(cid: str, mutate: Any, needle: str | None = None) -> None:
        r = json.loads(json.dumps(rig))
        mutate(r)
        p = _write(c / f"{cid}.yaml", yaml.safe_dump(r))
        perceive(cid, "rig", needle or p.name, rig_p=p)

    rig_case("rig-missing-fx", lambda r: r["color"].pop("fx"))
    rig_case("rig-missing-color", lambda r: r.pop("color"))
    rig_case("rig-wrong-type", lambda r: r["color"].__setitem__("width", "wide"))
    rig_case("rig-non-orthonormal-depth-to-color", lambda r: r["depth_to_color"].__setitem__(
        "rotation", [[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    rig_case("rig-non-orthonormal-base", lambda r: r["T_base_camera"].__setitem__(
        "rotation", [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    rig_case("rig-negative-focal", lambda r: r["color"].__setitem__("fx", -280.0))
    rig_case("rig-unknown-distortion-model", lambda r: r["depth"].__setitem__("distortion_model", "fisheye_v9"))
    rig_case("rig-distortion-wrong-length", lambda r: r["color"].__setitem__("distortion", [0.1, 0.2, 0.3]))
    rig_case("rig-nan-principal-point", lambda r: r["color"].__setitem__("cx", float("nan")))
    p = _write(c / "rig_binary.yaml", bytes(range(256)) * 4)
    perceive("rig-binary", "rig", p.name, rig_p=p)
    p = _write(c / "rig_empty.yaml", "")
    perceive("rig-empty", "rig", p.name, rig_p=p)
    p = _write(c / "rig_bad_yaml.yaml", "color: {width: 480, height: [270\n")
    perceive("rig-malformed-yaml", "rig", p.name, rig_p=p)
    perceive("rig-unknown-preset", "rig", "no-such-camera", rig_p="no-such-camera")

    # -- scene files ------------------------------------------------------------------------------
    scene_text = b["scene"].read_text()

    def scene_case(cid: str, text: str | bytes, command: str = "facts") -> None:
        p = _write(c / f"{cid}.json", text)
        if command == "facts":
            o = out / f"{cid}.lp"
            argv: tuple[str, ...] = ("facts", str(p), "-o", str(o))
        elif command == "explain":
            o = out / f"{cid}.never"
            argv = ("explain", str(p), INSTRUCTION)
        elif command == "pddl":
            o = out / f"{cid}_pddl"
            argv = ("pddl", str(p), INSTRUCTION, "-o", str(o))
        else:
            o = out / f"{cid}_plan.json"
            argv = ("plan", str(p), INSTRUCTION, "-o", str(o))
        cases.append(Case(cid, "scene", argv, p.name, (str(o),)))

    def scene_edit(mutate: Any) -> str:
        s = json.loads(scene_text)
        mutate(s)
        return json.dumps(s)

    scene_case("scene-malformed", scene_text.replace('"objects"', "'objects'", 1))
    scene_case("scene-truncated", scene_text[: len(scene_text) // 2], "plan")
    scene_case("scene-unknown-schema", scene_edit(lambda s: s.__setitem__("schema_version", "plantorv.scene/99")), "pddl")
    scene_case("scene-duplicate-ids", scene_edit(lambda s: s["objects"][1].__setitem__("id", s["objects"][0]["id"])), "explain")
    scene_case("scene-nan-position", scene_edit(lambda s: s["objects"][2].__setitem__(
        "position_base_m", [float("nan"), 0.1, 0.02])), "plan")
    scene_case("scene-empty-file", "")
    scene_case("scene-json-list", "[1, 2, 3]", "pddl")
    scene_case("scene-binary", bytes(range(256)) * 8)

    # -- label files ------------------------------------------------------------------------------
    for cid, data in (("labels-empty", ""), ("labels-binary", bytes(range(256)) * 4),
                      ("labels-only-comments", "# nothing here\n\n   \n")):
        p = _write(c / f"{cid}.txt", data)
        perceive(cid, "labels", p.name, extra=("--labels", str(p)))

    # -- instructions -----------------------------------------------------------------------------
    def instr(cid: str, command: str, text: str, needle: str = "instruction") -> None:
        if command == "explain":
            cases.append(Case(cid, "instruction", ("explain", str(b["scene"]), text), needle))
        elif command == "plan":
            o = out / f"{cid}_plan.json"
            cases.append(Case(cid, "instruction", ("plan", str(b["scene"]), text, "-o", str(o)), needle, (str(o),)))
        else:
            o = out / f"{cid}_run"
            cases.append(Case(cid, "instruction", ("solve", text, "--robot", "mock", "--scale", "0.25", "-o", str(o)),
                              needle, (str(o / "attempt_1" / "execution.log"),), robot=True))

    instr("instruction-empty", "explain", "")
    instr("instruction-whitespace", "plan", "   \t ")
    instr("instruction-1mb", "explain", ("put the red block in the red tray " * 30000)[: 1 << 20])
    instr("instruction-cyrillic", "explain", "положи кубики в лотки", needle="положи кубики в лотки")
    instr("instruction-cjk", "plan", "把积木放进托盘", needle="把积木放进托盘")
    instr("instruction-absent-objects", "plan", "put the banana in the fruit bowl")
    instr("instruction-empty-solve", "solve", "")
    instr("instruction-absent-solve", "solve", "put the banana in the fruit bowl")

    # -- plan files -------------------------------------------------------------------------------
    plan_text = b["plan"].read_text()

    def plan_case(cid: str, text: str, command: str = "execute", extra: tuple[str, ...] = ()) -> None:
        p = _write(c / f"{cid}.json", text)
        if command == "bt":
            o = out / f"{cid}_tree.txt"
            cases.append(Case(cid, "plan", ("bt", str(p), "-o", str(o), *extra), p.name, (str(o),)))
        else:
            o = out / f"{cid}_report.json"
            cases.append(Case(cid, "plan", ("execute", str(p), "--robot", "mock", "--scene", str(b["scene"]),
                                            "--report", str(o), *extra), p.name, (str(o),), robot=True))

    def plan_edit(mutate: Any) -> str:
        d = json.loads(plan_text)
        mutate(d)
        return json.dumps(d)

    plan_case("plan-malformed", plan_text[:-40] + "}}}", "bt")
    plan_case("plan-truncated", plan_text[: len(plan_text) // 2])
    plan_case("plan-missing-actions", plan_edit(lambda d: d.pop("actions")), "bt")
    plan_case("plan-unknown-object", plan_edit(lambda d: d["actions"][0]["steps"][0].__setitem__("object", "purple_unicorn")))
    plan_case("plan-unknown-step-kind", plan_edit(lambda d: d["actions"][0]["steps"][0].__setitem__("kind", "teleport")))
    plan_case("plan-negative-duration", plan_edit(lambda d: d["actions"][0].__setitem__("duration", -5.0)), "bt")
    plan_case("plan-unknown-schema", plan_edit(lambda d: d.__setitem__("schema_version", "plantorv.plan/99")))
    plan_case("plan-duplicate-index", plan_edit(lambda d: d["actions"][1].__setitem__("index", 0)))
    plan_case("plan-binary", "\x00\x01\x02plan")
    # A valid plan made for another scene (the tower demo), executed against the trays scene.
    o = out / "plan-scene-mismatch_report.json"
    cases.append(Case("plan-scene-mismatch", "plan", ("execute", str(b["tower_plan"]), "--robot", "mock", "--scene",
                                                     str(b["scene"]), "--report", str(o)),
                      b["scene"].name, (str(o),), robot=True))

    # -- evaluate / sim render --------------------------------------------------------------------
    empty_ds = c / "empty_dataset"
    empty_ds.mkdir(parents=True, exist_ok=True)
    cases.append(Case("evaluate-no-frames", "dataset", ("evaluate", str(empty_ds), "-o", str(out / "eval_empty")),
                      empty_ds.name, (str(out / "eval_empty" / "tables"),)))
    bad_rig = _write(c / "eval_rig.yaml", "color: {width: -1}\n")
    cases.append(Case("evaluate-bad-rig", "dataset", ("evaluate", str(b["ds"]), "--rig", str(bad_rig), "-o",
                                                      str(out / "eval_rig")), bad_rig.name,
                      (str(out / "eval_rig" / "tables"),)))
    bad_labels = _write(c / "eval_labels.txt", "")
    cases.append(Case("evaluate-empty-labels", "dataset", ("evaluate", str(b["ds"]), "--labels", str(bad_labels),
                                                           "--reference", "ground-truth", "-o", str(out / "eval_lab")),
                      bad_labels.name, (str(out / "eval_lab" / "tables"),)))
    for cid, text in (("world-malformed", "{\"objects\": ["), ("world-wrong-schema", json.dumps({"hello": "world"}))):
        p = _write(c / f"{cid}.json", text)
        cases.append(Case(cid, "world", ("sim", "render", "-o", str(out / cid), "--world", str(p), "--scale", "0.25"),
                          p.name, (str(out / cid / "rgb" / "rgb_dataset_1.png"),)))
    return cases


def main(argv: list[str]) -> int:
    root = Path(argv[0]) if argv else Path(__file__).parent / "generated"
    cases = build(root)
    for case in cases:
        print(f"{case.category:12s} {case.id}")
    print(f"{len(cases)} cases in {root}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
