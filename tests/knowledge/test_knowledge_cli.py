"""``plantorv facts`` and ``plantorv explain``: output, atomic files, one-line errors with exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import assert_one_line_error
from tests.knowledge.knowledge_catalogue import SCENES

TOWER = SCENES / "paper_tower.json"


def test_facts_prints_facts_and_derived_atoms(cli: Any) -> None:
    r = cli("facts", TOWER)
    assert r.code == 0, r.err
    assert "object(yellow_block). type(yellow_block,block)." in r.out
    assert "in(yellow_block,red_tray)." in r.out and "between(red_block,blue_tray,red_tray)." in r.out


def test_facts_writes_the_program_atomically(cli: Any, tmp_path: Path) -> None:
    out = tmp_path / "kb" / "facts.lp"
    r = cli("facts", TOWER, "-o", out)
    assert r.code == 0, r.err
    assert out.read_text() == r.out
    assert [p.name for p in out.parent.iterdir()] == ["facts.lp"]  # no temp file left behind


def test_facts_json_and_const(cli: Any) -> None:
    r = cli("facts", TOWER, "--json", "-c", "z_tol_mm=2")
    assert r.code == 0, r.err
    data = json.loads(r.out)
    assert data["consts"]["z_tol_mm"] == 2 and data["symbols"]["red_block"] == "b3"
    # tray contents are judged by the floor band (floor_max_mm), not by z_tol_mm
    assert "in(yellow_block,red_tray)" in data["atoms"]


def test_facts_on_a_sim_demo(cli: Any) -> None:
    r = cli("facts", "sim:demo:tower")
    assert r.code == 0, r.err
    assert "at_region(red_block,between_blue_tray_red_tray)." in r.out


def test_explain_shows_rules_and_left_out_objects(cli: Any) -> None:
    r = cli("explain", SCENES / "paper_colors.json", "put blocks in matching trays")
    assert r.code == 0, r.err
    assert "in(red_block_1,red_tray)   [to achieve]" in r.out
    assert "because: matching(red_block_1,red_tray) ← color(red_block_1,red), color(red_tray,red)" in r.out
    assert "left out:\n  yellow_block left out: no yellow tray" in r.out


def test_explain_json(cli: Any) -> None:
    r = cli("explain", TOWER, "put the orange block between the two trays", "--json")
    assert r.code == 0, r.err
    data = json.loads(r.out)
    assert data["atoms"] == ["at_region(orange_block,between_blue_tray_red_tray)"]


@pytest.mark.parametrize(("args", "needles"), [
    (("explain", TOWER, ""), ("instruction is empty",)),
    (("explain", TOWER, "put the green block in the red tray"), ("no green block in the scene; seen:",)),
    (("explain", TOWER, "wibble the red block"), ("unknown word 'wibble'",)),
    (("explain", TOWER, "put the red block in the red tray", "--parser", "oracle"), ("unknown goal-parser backend",)),
    (("facts", "missing.json"), ("missing.json", "not found")),
    (("facts", TOWER, "-c", "bogus=1"), ("bogus",)),
    (("facts", "sim:demo:nope"), ("unknown demo scene",)),
])
def test_bad_input_one_line_exit_2(cli: Any, args: tuple[Any, ...], needles: tuple[str, ...]) -> None:
    assert_one_line_error(cli(*args), *needles)


def test_scene_with_no_objects(cli: Any, tmp_path: Path) -> None:
    p = tmp_path / "empty.json"
    p.write_text(json.dumps({"image_size": {"width": 4, "height": 4}, "objects": []}))
    out = tmp_path / "f.lp"
    assert_one_line_error(cli("facts", p, "-o", out), "no objects")
    assert not out.exists()
    assert_one_line_error(cli("explain", p, "put the red block in the tray"), "no objects")
