"""Feasibility before motion (issue #14): a plan with a pose the UR3 cannot take is refused with the
action and the pose named, and no robot command is sent."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from plantorv.sim.scenes import make_object
from plantorv.sim.world import World
from tests.conftest import CliResult, assert_error_line


def test_a_place_on_a_tower_too_high_for_the_arm_is_refused_before_motion(tmp_path: Path,
                                                                          cli: Callable[..., CliResult]) -> None:
    w = World(name="tall", labels=["Red block", "Blue block", "Green block", "White block", "Yellow block"])
    for c in ("red", "blue", "green", "white"):  # a 24 cm tower
        w.add(make_object(w, f"{c.title()} block", "block", c, (0.055, 0.055, 0.06)), 0.26, 0.0, 0.0)
    w.add(make_object(w, "Yellow block", "block", "yellow", (0.05, 0.05, 0.06)), 0.20, 0.12, 0.0)
    w.save(tmp_path / "tall.json")
    r = cli("solve", "put the yellow block on the white block", "--demo", f"sim:file:{tmp_path / 'tall.json'}",
            "--out", tmp_path / "run")
    assert_error_line(r, "goal unreachable for the arm", "stack(arm1, yellow_block, white_block)",
                      "no inverse-kinematics solution", "nothing was sent")
    assert not (tmp_path / "run" / "execution.log").exists()
    assert World.load(tmp_path / "run" / "world_before.json").get("yellow_block").support == "table"
