"""Verification by object class: symbols change between perceptions, counts and classes do not."""

from __future__ import annotations

from plantorv.knowledge.verification import verify_by_class
from plantorv.model.symbolic import Atom, ObjectSymbol, SymbolicState


def _obj(sym: str, tag: str, typ: str, color: str) -> ObjectSymbol:
    return ObjectSymbol(symbol=sym, scene_id=sym, type=typ, tag=tag, color=color)  # type: ignore[arg-type]


BEFORE = SymbolicState(
    objects=(
        _obj("blue_block_1", "Blue block", "block", "blue"),
        _obj("blue_block_2", "Blue block", "block", "blue"),
        _obj("blue_tray", "Blue tray", "tray", "blue"),
    ),
    atoms=(Atom(predicate="on_table", args=("blue_block_1",)), Atom(predicate="on_table", args=("blue_block_2",))),
)
GOAL = (Atom(predicate="in", args=("blue_block_1", "blue_tray")), Atom(predicate="in", args=("blue_block_2", "blue_tray")))


def test_renamed_symbols_still_verify() -> None:
    # the re-perceived scene numbers the two blocks the other way round and calls the tray differently
    after = SymbolicState(
        objects=(_obj("b_2", "Blue block", "block", "blue"), _obj("b_1", "Blue block", "block", "blue"),
                 _obj("tray_x", "Blue tray", "tray", "blue")),
        atoms=(Atom(predicate="in", args=("b_1", "tray_x")), Atom(predicate="in", args=("b_2", "tray_x"))),
    )
    holds, notes = verify_by_class(GOAL, BEFORE, after)
    assert holds == {str(GOAL[0]): True, str(GOAL[1]): True} and notes == []


def test_a_lost_object_is_unmet_not_forgotten() -> None:
    # perception merged one block into the tray: only one blue block is seen, in the tray
    after = SymbolicState(
        objects=(_obj("b", "Blue block", "block", "blue"), _obj("t", "Blue tray", "tray", "blue")),
        atoms=(Atom(predicate="in", args=("b", "t")),),
    )
    holds, notes = verify_by_class(GOAL, BEFORE, after)
    assert sorted(holds.values()) == [False, True]
    assert notes == ["lost sight of 1 of 2 'blue block'"]


def test_wrong_tray_is_unmet() -> None:
    after = SymbolicState(
        objects=(*BEFORE.objects, _obj("red_tray", "Red tray", "tray", "red")),
        atoms=(Atom(predicate="in", args=("blue_block_1", "red_tray")), Atom(predicate="in", args=("blue_block_2", "blue_tray"))),
    )
    holds, _ = verify_by_class(GOAL, BEFORE, after)
    assert sorted(holds.values()) == [False, True]


def test_an_unrelated_object_vanishing_does_not_fail_the_goal() -> None:
    before = BEFORE.model_copy(update={"objects": (*BEFORE.objects, _obj("unknown_object", "Unknown object", "unknown", ""))})
    after = SymbolicState(
        objects=BEFORE.objects,
        atoms=(Atom(predicate="in", args=("blue_block_1", "blue_tray")), Atom(predicate="in", args=("blue_block_2", "blue_tray"))),
    )
    holds, notes = verify_by_class(GOAL, before, after)
    assert all(holds.values()) and notes == []
