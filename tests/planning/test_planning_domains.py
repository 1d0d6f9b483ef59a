"""Domains parse, problems are written as PDDL that re-reads and re-solves, domain choice is automatic."""

from __future__ import annotations

from pathlib import Path

import pytest

from plantorv.errors import PlanningError
from plantorv.planning import domains
from plantorv.planning.engines import race
from plantorv.planning.solve import prepare, write_pddl
from tests.planning import scenes


@pytest.mark.parametrize("name", domains.DOMAINS)
def test_planning_each_domain_parses(name: str) -> None:
    from unified_planning.io import PDDLReader

    p = PDDLReader().parse_problem(str(domains.domain_path(name)))
    assert p.name == name
    assert all(type(a).__name__ == "DurativeAction" for a in p.actions)
    assert "CONTINUOUS_TIME" in p.kind.features
    assert {"free"} <= {f.name for f in p.fluents}


def test_planning_unknown_domain_is_an_error() -> None:
    with pytest.raises(PlanningError, match="unknown domain 'nope'"):
        domains.domain_text("nope")


def test_planning_domain_choice_follows_the_goal() -> None:
    st, g = scenes.sort_trays(2)
    assert prepare(st, g)[1] == "tray-sorting"
    st, g = scenes.tower(3)
    assert prepare(st, g)[1] == "stacking"
    st, g = scenes.colors()
    assert prepare(st, g)[1] == "tabletop"


def test_planning_problem_keeps_only_relevant_objects() -> None:
    st, _ = scenes.colors()
    from plantorv.model.symbolic import Goal

    g = Goal(instruction="", atoms=(scenes.at("on", "blue_block", "yellow_block"),))
    task, dom, problem = prepare(st, g)
    # orange stands on blue: it must be moved first, so it is kept; red and green are not
    assert set(task.items) == {"blue_block", "yellow_block", "orange_block"}
    assert dom == "stacking"
    assert {o.name for o in problem.all_objects} == {"arm1", "blue_block", "yellow_block", "orange_block"}


def test_planning_forced_domain_that_cannot_express_the_goal() -> None:
    st, g = scenes.colors()
    with pytest.raises(PlanningError, match="domain tray-sorting cannot express goal at_region"):
        prepare(st, g, domain="tray-sorting")


@pytest.mark.parametrize("maker", [scenes.sort_trays, scenes.tower, scenes.colors])
def test_planning_written_pddl_rereads_and_resolves(tmp_path: Path, maker) -> None:  # type: ignore[no-untyped-def]
    from unified_planning.io import PDDLReader

    st, g = maker()
    _, dom, problem = prepare(st, g)
    d, p = write_pddl(problem, dom, tmp_path)
    assert d.read_text() == domains.domain_text(dom)  # the shipped domain, verbatim
    again = PDDLReader().parse_problem(str(d), str(p))
    assert len(again.goals) > 0 and {o.name for o in again.all_objects} == {o.name for o in problem.all_objects}
    winner, _ = race(again, ["tamer"], 20.0, lambda o: True)
    assert winner.status == "solved" and winner.actions


@pytest.mark.parametrize("name", domains.DOMAINS)
def test_planning_fast_reader_builds_what_pddlreader_builds(name: str) -> None:
    from unified_planning.io import PDDLReader, PDDLWriter

    ours = domains.parsed_domain(name)
    stock = PDDLReader().parse_problem_string(domains.domain_text(name))
    assert PDDLWriter(ours).get_domain() == PDDLWriter(stock).get_domain()
    assert ours == stock and ours.kind == stock.kind


@pytest.mark.parametrize("bad", [
    "(define (domain d) (:types a - b))",
    "(define (domain d) (:types a) (:predicates (p ?x - a)) (:durative-action m :parameters (?x - a)"
    " :duration (<= ?duration 3) :condition (at start (p ?x)) :effect (at end (p ?x))))",
    "(define (domain d) (:types a",
])
def test_planning_fast_reader_rejects_what_it_does_not_support(bad: str) -> None:
    from plantorv.planning.pddl_model import read_domain

    with pytest.raises((ValueError, AssertionError)):
        read_domain(bad)


@pytest.mark.parametrize("maker", [scenes.colors, lambda: scenes.tower(6)])
def test_planning_an_item_goes_onto_another_only_where_the_goal_puts_it(maker) -> None:  # type: ignore[no-untyped-def]
    """Seed 5083 of the varied soak: LPG parked a block on another in a tray and undid it later (16 actions
    for 6 moves); a block set aside goes on the table."""
    st, g = maker()
    _, dom, problem = prepare(st, g)
    stackable = {tuple(str(a) for a in k.args) for k, v in problem.initial_values.items()
                 if k.is_fluent_exp() and k.fluent().name == "stackable" and v.bool_constant_value()}
    assert stackable == {a.args for a in g.atoms if a.predicate == "on"}
    from plantorv.planning.solve import plan_goal

    plan = plan_goal(st, g, planner="lpg", timeout_s=30)
    stacked = {tuple(a.parameters[1:]) for a in plan.actions if a.name == "stack"}
    assert stacked == stackable, (dom, [(a.name, a.parameters) for a in plan.actions])
