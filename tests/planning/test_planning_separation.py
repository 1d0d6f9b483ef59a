"""PDDL 2.1 ε-separation (issue #14's VAL target, #18): every emitted plan keeps the happenings of
interfering actions at least 0.01 s apart (VAL's default tolerance), durations unchanged, and stays valid;
actions that do not interfere stay free to overlap (two arms: test_planning_solve's parallel test)."""

from __future__ import annotations

from fractions import Fraction

import pytest

from plantorv.planning import convert, engines
from plantorv.planning.separation import EPSILON_S, constraints, earliest_starts, min_separation, separate
from plantorv.planning.solve import plan_goal, prepare
from tests.planning.scenes import sort_trays


def _raw(plan) -> list[engines.RawAction]:  # type: ignore[no-untyped-def]
    return [(str(a.start), a.name, a.parameters, str(a.duration)) for a in plan.actions]


@pytest.mark.parametrize("planner", ["lpg", "tamer"])
def test_emitted_plans_keep_dependent_happenings_epsilon_apart(planner: str) -> None:
    st, g = sort_trays(4)
    plan = plan_goal(st, g, planner=planner, timeout_s=30)
    _, _, problem = prepare(st, g)
    gap = min_separation(problem, _raw(plan))
    assert gap is not None and gap >= EPSILON_S - Fraction(1, 10**6), gap


def test_lpg_style_gaps_are_widened_and_the_plan_stays_valid() -> None:
    st, g = sort_trays(4)
    plan = plan_goal(st, g, planner="lpg", timeout_s=30)
    _, _, problem = prepare(st, g)
    # squeeze: each action 0.0001 s after the one before it ends, as LPG writes them
    squeezed, t = [], Fraction(0)
    for a in sorted(plan.actions, key=lambda a: a.start):
        squeezed.append((str(t), a.name, a.parameters, str(a.duration)))
        t += Fraction(str(a.duration)) + Fraction(1, 10000)
    convert.validate(problem, convert.to_up_plan(problem, squeezed), "test")  # valid, but too tight for VAL
    assert min_separation(problem, squeezed) == Fraction(1, 10000)
    spaced = separate(problem, squeezed)
    assert spaced is not None and min_separation(problem, spaced) >= EPSILON_S
    assert [d for *_, d in spaced] == [d for *_, d in squeezed]  # durations kept
    convert.validate(problem, convert.to_up_plan(problem, spaced), "test")
    grown = max(Fraction(s) + Fraction(d) for s, _, _, d in spaced) - t
    assert 0 <= grown <= len(spaced) * EPSILON_S


def test_contradicting_orders_have_no_schedule() -> None:
    # j must start ≥ 1 after i and i ≥ 1 after j: a positive cycle
    assert earliest_starts(2, [(0, 1, Fraction(1)), (1, 0, Fraction(1))], [Fraction(0)] * 2) is None
    assert earliest_starts(2, [(0, 1, Fraction(1))], [Fraction(0)] * 2) == [0, 1]


def test_simultaneous_interfering_happenings_are_ordered_by_position() -> None:
    st, g = sort_trays(2)
    plan = plan_goal(st, g, planner="lpg", timeout_s=30)
    _, _, problem = prepare(st, g)
    raw = _raw(plan)
    same = [(raw[0][0], *raw[0][1:]), (raw[0][0], *raw[1][1:])]  # both start at one instant, same arm
    cons = constraints(problem, same)
    assert (0, 1, EPSILON_S) in cons
