"""`sim:` source strings are written and recognised by one module (issue #16), and each form loads."""

from __future__ import annotations

from pathlib import Path

from plantorv.sim.scenes import load_world
from plantorv.sim.source import as_sim_source, demo_source, file_source, is_sim_source, random_source


def test_each_source_form_loads_its_world(tmp_path: Path) -> None:
    demo = load_world(demo_source("tower"))
    assert load_world(as_sim_source("tower")).to_json() == demo.to_json()
    assert as_sim_source(random_source(7, 2)) == "sim:random:7:2"
    demo.save(tmp_path / "w.json")
    assert load_world(file_source(tmp_path / "w.json")).to_json() == demo.to_json()
    assert is_sim_source("sim:demo:trays") and not is_sim_source("scene.json") and not is_sim_source(None)
