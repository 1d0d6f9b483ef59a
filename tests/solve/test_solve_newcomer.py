"""A newcomer's first hour (issue #15): exits a script can trust, mistakes refused before any photo,
files with the user's umask and run folders that never mix two runs."""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import assert_one_line_error

INSTRUCTION = "put blocks in matching trays"


def test_ctrl_c_exits_130_with_one_line_and_marks_the_run_folder(tmp_path: Path, cli, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from plantorv.cli.solve import loop

    def interrupted(*_a: Any, **_k: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(loop, "run_solve", interrupted)
    r = cli("solve", INSTRUCTION, "-o", tmp_path / "run")
    assert r.code == 130, (r.code, r.err)
    assert r.err.strip() == "plantorv: error: interrupted"
    rec = json.loads((tmp_path / "run" / "run.json").read_text(encoding="utf-8"))
    assert rec["outcome"] == "interrupted" and "Ctrl-C" in rec["reason"]


def test_an_interrupt_outside_solve_also_exits_130(cli, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    from plantorv.cli import cmd_core

    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(cmd_core, "backends", interrupted)  # run() builds the app anew, with this one
    r = cli("backends")
    assert r.code == 130 and r.err.strip() == "plantorv: error: interrupted", (r.code, r.err)


@pytest.mark.parametrize("argv, needle", [
    (["solve", "--bogus", "x"], "No such option: --bogus"),
    (["solve"], "Missing argument"),
    (["solvex"], "No such command"),
    (["solve", INSTRUCTION, "--timeout", "abc"], "--timeout"),
])
def test_usage_errors_are_one_line_exit_2(cli, argv: list[str], needle: str) -> None:  # type: ignore[no-untyped-def]
    r = cli(*argv)
    assert_one_line_error(r, needle, "--help")
    assert r.err.startswith("plantorv: error: ")


@pytest.mark.parametrize("extra, needle", [
    ([""], "the instruction is empty"),
    (["hello world"], "cannot read 'hello world'"),
    ([INSTRUCTION, "--robot", "foo"], "unknown robot 'foo'"),
    ([INSTRUCTION, "--robot", "ur3://"], "give the robot's address"),
    ([INSTRUCTION, "--planner", "lpgg"], "unknown planner backend 'lpgg'"),
    ([INSTRUCTION, "--domain", "kitchen"], "unknown domain 'kitchen'"),
    ([INSTRUCTION, "--segmenter", "sam3"], "unknown segmenter 'sam3'"),
    ([INSTRUCTION, "--annotator", "gpt"], "unknown annotator 'gpt'"),
    ([INSTRUCTION, "--depth-source", "lidar"], "unknown depth 'lidar'"),
    ([INSTRUCTION, "--depth-method", "mean"], "unknown depth method 'mean'"),
    ([INSTRUCTION, "--segmenter", "sam-onnx", "--model-dir", "/no/such/models"],
     "segmenter 'sam-onnx' cannot run: sam-onnx model dir /no/such/models does not exist"),
])
def test_mistakes_are_refused_before_any_photo(tmp_path: Path, cli, extra: list[str], needle: str) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "run"
    r = cli("solve", *extra, "-o", out)
    assert_one_line_error(r, needle)
    assert not out.exists(), "a refused run must not have started (no run folder, no photo)"


def test_a_real_photo_is_refused_up_front_for_the_sim_robot_and_without_T_base_camera(tmp_path: Path, cli) -> None:  # type: ignore[no-untyped-def]
    rig = tmp_path / "rig.yaml"
    rig.write_text("color: {width: 64, height: 48, fx: 60, fy: 60, cx: 32, cy: 24}\n", encoding="utf-8")
    for name in ("rgb.png", "depth.png"):  # never read: the refusal comes first
        (tmp_path / name).write_bytes(b"")
    files = ["--rgb", tmp_path / "rgb.png", "--depth", tmp_path / "depth.png", "--rig", rig]
    r = cli("solve", INSTRUCTION, *files, "-o", tmp_path / "a")
    assert_one_line_error(r, "--robot sim acts on a simulator world")
    r = cli("solve", INSTRUCTION, *files, "--robot", "ur3://192.0.2.1", "-o", tmp_path / "b")
    assert_one_line_error(r, "T_base_camera", "plantorv calibrate")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_a_misspelt_rig_key_is_refused_naming_the_nearest_one(tmp_path: Path) -> None:
    from plantorv.errors import RigError
    from plantorv.io.rigfile import parse_rig

    base = "color: {width: 640, height: 480, fx: 600, fy: 600, cx: 320, cy: 240}\n"
    with pytest.raises(RigError, match="unknown key 'T_base_camerra'; did you mean 'T_base_camera'"):
        parse_rig(base + "T_base_camerra: {rotation: [[1,0,0],[0,1,0],[0,0,1]], translation_m: [0,0,1]}\n")
    with pytest.raises(RigError, match="unknown key 'translation' in T_base_camera; did you mean 'translation_m'"):
        parse_rig(base + "T_base_camera: {rotation: [[1,0,0],[0,1,0],[0,0,1]], translation: [0,0,1]}\n")
    with pytest.raises(RigError, match="unknown key 'fxx' in color"):
        parse_rig("color: {width: 640, height: 480, fxx: 600, fy: 600, cx: 320, cy: 240}\n")
    assert parse_rig(base + "x_lab_note: bench 3\n").color.width == 640  # the user's own keys


@pytest.fixture
def umask_027() -> Iterator[None]:
    old = os.umask(0o027)
    yield
    os.umask(old)


def test_files_are_written_with_the_users_umask(tmp_path: Path, umask_027: None) -> None:
    from plantorv.io.atomic import write_text_atomic

    p = write_text_atomic(tmp_path / "a.json", "{}")
    assert stat.S_IMODE(p.stat().st_mode) == 0o640
    p.chmod(0o600)  # an existing file keeps the mode its owner gave it
    write_text_atomic(p, "{}")
    assert stat.S_IMODE(p.stat().st_mode) == 0o600


def test_a_reused_run_folder_holds_only_the_new_run(tmp_path: Path) -> None:
    from plantorv.cli.solve.runfolder import RunFolder, load_run
    from plantorv.errors import InputError

    first = RunFolder.create(tmp_path / "run", INSTRUCTION, {})
    for why in ("initial", "replan", "replan"):
        first.new_attempt(why)
        first.write_text("scene.json", "{}")
    first.publish_latest()
    first.finish("failed", "three attempts")
    (tmp_path / "run" / "my_notes.txt").write_text("mine")
    second = RunFolder.create(tmp_path / "run", INSTRUCTION, {})
    second.new_attempt("initial")
    second.finish("verified")
    names = sorted(p.name for p in (tmp_path / "run").iterdir())
    assert names == ["attempt_1", "my_notes.txt", "run.json"], names
    assert len(load_run(tmp_path / "run")["attempts"]) == 1

    other = tmp_path / "photos"
    other.mkdir()
    (other / "IMG_1.png").write_bytes(b"x")
    with pytest.raises(InputError, match="not empty and holds no earlier run"):
        RunFolder.create(other, INSTRUCTION, {})
    assert (other / "IMG_1.png").is_file()


def test_report_says_each_reason_once() -> None:
    from plantorv.cli.solve.runfolder import report_text

    first, second = "action failed: grasp missed on red_block", "unmet after execution: in(red_block,red_tray)"
    text = report_text({"instruction": INSTRUCTION, "outcome": "failed", "reason": second, "attempts": [
        {"attempt": 1, "why": "initial", "outcome": "replan", "reason": first},
        {"attempt": 2, "why": first, "outcome": "failed", "reason": second}]})
    assert text.count(first) == 1 and text.count(second) == 1, text
    assert "attempt 2: failed (after attempt 1)" in text


def test_the_solve_summary_counts_atoms_and_says_simulated_seconds(tmp_path: Path, cli) -> None:  # type: ignore[no-untyped-def]
    r = cli("solve", "put the blue blocks in the blue tray", "--demo", "colors", "-o", tmp_path / "run")
    assert r.code == 0, r.err
    goal = json.loads((tmp_path / "run" / "verify.json").read_text(encoding="utf-8"))["atoms"]
    n = sum(not k.endswith("(re-grounded)") for k in goal)
    assert f"all {n} goal atoms hold" in r.err and f"all {len(goal)} goal" not in r.err.replace(f"all {n} goal", "")
    assert " s simulated, " in r.err


def test_a_network_backend_without_its_key_or_endpoint_is_refused_before_any_photo(
        tmp_path: Path, cli, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Availability is judged with the run's options: the public VLM without its key, an LLM parser with
    neither endpoint nor key — one line, exit 2, no run folder."""
    for var in ("OPENAI_API_KEY", "ANTHROPIC_API_KEY", "PLANTORV_LLM_ENDPOINT", "PLANTORV_LLM_API_KEY"):
        monkeypatch.delenv(var, raising=False)
    out = tmp_path / "run"
    assert_one_line_error(cli("solve", INSTRUCTION, "--annotator", "openai", "-o", out),
                          "annotator 'openai' cannot run", "OPENAI_API_KEY")
    assert not out.exists()
    config = tmp_path / "llm.toml"
    config.write_text('[knowledge]\nparser = "llm"\n', encoding="utf-8")
    assert_one_line_error(cli("solve", INSTRUCTION, "--config", config, "-o", out),
                          "instruction parser 'llm' cannot run", "no endpoint or API key")
    assert not out.exists()
