"""Objects named like a PDDL keyword or a domain name (#18): they plan, and domain, problem, plan text and
plan.json agree on their names (planning.names)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from plantorv.model.symbolic import Atom, Goal, SymbolicState
from plantorv.planning.names import PDDL_KEYWORDS, escaped_names
from plantorv.planning.render import pddl_plan_text
from plantorv.planning.solve import plan_goal, prepare, write_pddl
from tests.planning import val
from tests.planning.scenes import at, block, tray

# Domain names of the shipped domains and PDDL keywords an object might be tagged with.
RESERVED = ["room", "item", "graspable", "stack", "pick_up", "on_table", "holding", "time", "goal", "init",
            "objects", "at", "start", "end", "and", "domain", "duration", "block"]


def _sort(names: list[str]) -> tuple[SymbolicState, Goal]:
    objs = [tray("red_tray", 0.30, 0.18, "red"), tray("blue_tray", 0.30, -0.18, "blue")]
    atoms, goal = [], []
    for i, s in enumerate(names):
        c = "red" if i % 2 == 0 else "blue"
        objs.append(block(s, 0.20 + 0.05 * (i % 4), -0.10 + 0.05 * (i // 4), color=c))
        atoms += [at("on_table", s), at("clear", s)]
        goal.append(at("in", s, f"{c}_tray"))
    return SymbolicState(objects=tuple(objs), atoms=tuple(atoms)), Goal(instruction="sort", atoms=tuple(goal))


def _tower(names: list[str]) -> tuple[SymbolicState, Goal]:
    objs = [block(s, 0.22 + 0.06 * i, -0.05, color="red") for i, s in enumerate(names)]
    atoms = [a for s in names for a in (at("on_table", s), at("clear", s))]
    goal = tuple(Atom(predicate="on", args=(names[i], names[i + 1])) for i in range(len(names) - 1))
    return SymbolicState(objects=tuple(objs), atoms=tuple(atoms)), Goal(instruction="tower", atoms=goal)


def test_escaped_names_avoid_every_reserved_name_and_each_other() -> None:
    names = escaped_names(["room", "room_1", "time", "red_block"], {"room", "in"})
    assert names == {"room": "room_2", "time": "time_1"}
    assert not set(names.values()) & (PDDL_KEYWORDS | {"room", "in", "room_1", "red_block"})


@pytest.mark.parametrize(("case", "planner"), [("sort", "lpg"), ("sort", "tamer"), ("tower", "auto")])
def test_objects_named_like_keywords_or_domain_names_plan_and_their_files_agree(case: str, planner: str, tmp_path: Path) -> None:
    names = RESERVED[:8] if case == "sort" else RESERVED[8:12]
    st, g = (_sort if case == "sort" else _tower)(names)
    plan = plan_goal(st, g, planner=planner, timeout_s=60)  # was: "Name room already defined!"
    assert plan.validated and plan.actions
    moved = {p for a in plan.actions for p in a.parameters}
    assert set(names) <= moved | {g.atoms[-1].args[1]}  # plan.json speaks the state's symbols
    assert plan.pddl_names and set(plan.pddl_names) <= set(names)
    _, dom, problem = prepare(st, g)
    domain_file, problem_file = write_pddl(problem, dom, tmp_path)
    objects = re.search(r"\(:objects(.*?)\)", problem_file.read_text(), re.S)
    assert objects is not None
    declared = set(objects.group(1).replace("-", " ").split())
    text = pddl_plan_text(plan)
    used = {w for line in text.splitlines() if not line.startswith(";") for w in re.findall(r"\(([^)]*)\)", line)[0].split()[1:]}
    assert used <= declared, (used - declared, declared)  # the plan text names what the problem declares
    assert not (set(plan.pddl_names.values()) & PDDL_KEYWORDS)
    plan_file = tmp_path / "plan.pddl"
    plan_file.write_text(text)
    out = val.validate(domain_file, problem_file, plan_file, timeout_s=60)
    if out is not None:  # (where ../shared/tools/val is there)
        assert "Plan valid" in out.stdout, out.stdout[-2000:]
