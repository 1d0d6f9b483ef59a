"""Planning for the user's own PDDL (issue #18): ``plantorv plan --domain D.pddl --problem P.pddl``, temporal
and classical, ``either`` types, the same engines, validation, ε-separation and outputs; bad files in one line."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from plantorv.errors import InputError
from plantorv.planning import userpddl
from plantorv.planning.either import compile_either
from tests.conftest import assert_error_line
from tests.planning import val
from tests.planning.ipc_style import SUITES


def _files(tmp: Path, suite: str, size: int) -> tuple[Path, Path]:
    d, p = SUITES[suite](size)
    (tmp / "d.pddl").write_text(d)
    (tmp / "p.pddl").write_text(p)
    return tmp / "d.pddl", tmp / "p.pddl"


def _val(domain: Path, problem: Path, plan: Path) -> bool | None:
    r = val.validate(domain, problem, plan, timeout_s=60)
    return None if r is None else r.returncode == 0


@pytest.mark.parametrize(("suite", "size"), [("satellite", 3), ("driverlog", 4), ("rovers", 4), ("depots", 4)])
def test_a_temporal_problem_plans_through_the_cli_with_every_output(tmp_path: Path, cli: Any, suite: str, size: int) -> None:
    d, p = _files(tmp_path, suite, size)
    r = cli("plan", "--domain", d, "--problem", p, "-o", tmp_path / "plan.json", "--pddl-plan", tmp_path / "plan.pddl",
            "--gantt", tmp_path / "gantt.png", "--timeline", "--planner", "lpg")
    assert r.code == 0, r.err
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["validated"] and plan["user_pddl"] == [str(d), str(p)] and not plan["classical"]
    assert plan["domain"] == SUITES[suite](size)[0].split("(domain ")[1].split(")")[0]
    assert plan["actions"] and (tmp_path / "gantt.png").stat().st_size > 0
    text = (tmp_path / "plan.pddl").read_text().splitlines()[1:]
    assert len(text) == len(plan["actions"]) and all(line.split(": (")[0].replace(".", "").isdigit() for line in text)
    assert "makespan" in r.out
    if suite == "driverlog":  # the either-typed 'walk' copies are read back as 'walk'
        assert not any("__" in a["name"] for a in plan["actions"])
    assert _val(d, p, tmp_path / "plan.pddl") in (True, None)


def test_dependent_happenings_are_at_least_epsilon_apart() -> None:
    import tempfile

    from plantorv.planning.separation import EPSILON_S, constraints

    with tempfile.TemporaryDirectory() as t:
        d, p = _files(Path(t), "satellite", 4)
        user = userpddl.read(d, p)
        plan = userpddl.solve(user, "lpg", 60)
    raw = [(str(a.start), a.name, a.parameters, str(a.duration)) for a in plan.actions]
    cons = constraints(user.problem, raw, Fraction(0), userpddl._touch_fn(user.problem), userpddl._meet)
    starts = [Fraction(a[0]) for a in raw]
    gaps = [starts[j] - starts[i] - c for i, j, c in cons]
    assert gaps and min(gaps) >= EPSILON_S - Fraction(1, 10**6)


def test_a_classical_problem_gets_a_sequential_plan(tmp_path: Path, cli: Any) -> None:
    d, p = _files(tmp_path, "blocksworld", 8)
    r = cli("plan", "--domain", d, "--problem", p, "-o", tmp_path / "plan.json", "--pddl-plan", tmp_path / "plan.pddl")
    assert r.code == 0, r.err
    plan = json.loads((tmp_path / "plan.json").read_text())
    assert plan["classical"] and [a["start"] for a in plan["actions"]] == list(range(len(plan["actions"])))
    lines = (tmp_path / "plan.pddl").read_text().splitlines()[1:]
    assert lines and all(line.startswith("(") and line.endswith(")") for line in lines)
    assert "steps" in r.out
    assert _val(d, p, tmp_path / "plan.pddl") in (True, None)


def test_either_types_compile_to_copies_and_a_common_supertype() -> None:
    text, renamed = compile_either(SUITES["driverlog"](1)[0])
    assert "either" not in text
    assert renamed == {"walk__driver": "walk"}
    assert "(at ?x - object ?l - location)" in text
    assert compile_either(SUITES["satellite"](1)[0]) == (SUITES["satellite"](1)[0], {})
    two = "(define (domain e) (:types a b - t t) (:predicates (p ?x - t)) (:action go :parameters (?x - (either a b)) :precondition (p ?x) :effect (not (p ?x))))"
    text, renamed = compile_either(two)
    assert renamed == {"go__a": "go", "go__b": "go"}
    with pytest.raises(InputError, match="either"):
        compile_either("(define (domain e) (:types a - (either b c)))")


def test_an_unsolvable_problem_is_one_line_and_writes_nothing(tmp_path: Path, cli: Any) -> None:
    d, p = _files(tmp_path, "blocksworld", 3)
    p.write_text(p.read_text().replace("(:goal (and", "(:goal (and (holding b1) (holding b2)"))
    r = cli("plan", "--domain", d, "--problem", p, "-o", tmp_path / "plan.json", "--timeout", "20")
    assert_error_line(r, "goal unreachable")
    assert not (tmp_path / "plan.json").exists()


@pytest.mark.parametrize(("change", "names"), [
    ("missing-domain", "no domain file"),
    ("missing-problem", "no problem file"),
    ("bad-domain", "d.pddl"),
    ("bad-problem", "p.pddl"),
    ("unknown-type", "unknown name"),
])
def test_bad_files_are_one_line_naming_the_file(tmp_path: Path, cli: Any, change: str, names: str) -> None:
    d, p = _files(tmp_path, "blocksworld", 3)
    if change == "missing-domain":
        d.unlink()
    elif change == "missing-problem":
        p.unlink()
    elif change == "bad-domain":
        d.write_text(d.read_text()[:-40])
    elif change == "bad-problem":
        p.write_text(p.read_text().replace("(:init", "(:init (", 1))
    else:
        p.write_text(p.read_text().replace("- block", "- brick"))
    r = cli("plan", "--domain", d, "--problem", p, "-o", tmp_path / "plan.json")
    assert_error_line(r, names)
    assert not (tmp_path / "plan.json").exists()


def test_the_options_that_do_not_go_together_are_refused(tmp_path: Path, cli: Any) -> None:
    d, p = _files(tmp_path, "blocksworld", 3)
    assert_error_line(cli("plan", "--domain", d, "-o", tmp_path / "x.json"), "--problem")
    assert_error_line(cli("plan", "--problem", p, "-o", tmp_path / "x.json"), "--domain D.pddl")
    assert_error_line(cli("plan", "sim:demo:tray_sorting", "--domain", d, "--problem", p, "-o", tmp_path / "x.json"),
                      "cannot go with")
    assert_error_line(cli("plan", "-o", tmp_path / "x.json"), "give a scene")


def test_a_user_plan_is_never_executed(tmp_path: Path, cli: Any) -> None:
    d, p = _files(tmp_path, "blocksworld", 3)
    assert cli("plan", "--domain", d, "--problem", p, "-o", tmp_path / "plan.json").code == 0
    r = cli("execute", tmp_path / "plan.json")
    assert_error_line(r, "user's domain")
    from plantorv.errors import ExecutionError
    from plantorv.execution.compiler import compile_plan
    from plantorv.execution.inputs import load_plan

    with pytest.raises(ExecutionError, match="user's domain"):  # nor through the API
        compile_plan(load_plan(tmp_path / "plan.json"))
