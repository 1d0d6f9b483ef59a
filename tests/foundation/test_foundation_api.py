"""The public API (issue #16): a script needs `import plantorv` only, light to import, and the README's
example runs the pipeline end to end on the simulator; `solve` is the closed loop without the CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import plantorv as pv


def test_import_plantorv_stays_light() -> None:
    code = "import sys, plantorv; print(sorted(m for m in ('numpy', 'cv2', 'unified_planning', 'clingo') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]"
    assert (Path(pv.__file__).parent / "py.typed").is_file()


def test_the_pipeline_through_the_public_names() -> None:
    world = pv.demo_world("colors")
    frame = pv.render_frame(world, scale=0.5)
    scene = pv.perceive(frame, labels=world.labels)
    kb = pv.facts(scene)
    goal = pv.parse_goal("put the blue blocks in the blue tray", kb.state)
    plan = pv.plan(kb.state, goal, timeout_s=30)
    assert plan.actions and plan.validated
    tree = pv.compile_tree(plan)
    assert tree.root is not None
    report = pv.execute(plan, scene, pv.make_robot("sim", world=world), speed=0.25)
    assert report.success, report.summary()


def test_solve_is_the_closed_loop_without_the_cli(tmp_path: Path) -> None:
    result = pv.solve("put blocks in matching trays", out=tmp_path / "run")
    assert result.outcome == "verified", result.reason
    assert json.loads((tmp_path / "run" / "run.json").read_text(encoding="utf-8"))["outcome"] == "verified"


def test_errors_are_plantorv_errors() -> None:
    with pytest.raises(pv.PlantorvError, match="unknown robot"):
        pv.solve("put blocks in matching trays", robot="foo")
    with pytest.raises(AttributeError):
        _ = pv.no_such_thing  # type: ignore[attr-defined]


def test_no_public_name_is_shadowed_by_a_subpackage() -> None:
    import pkgutil

    subpackages = {m.name for m in pkgutil.iter_modules(pv.__path__)}
    assert not set(pv.__all__) & subpackages, set(pv.__all__) & subpackages
