"""Symbol table: stable, safe, two-way names for scene objects."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from plantorv.knowledge.symbols import RESERVED, SYMBOL_RE, SymbolTable, slug

tags = st.text(alphabet=st.characters(codec="utf-8", categories=("L", "N", "P", "Zs")), max_size=30)
ids = st.text(min_size=1, max_size=12)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(ids, tags), max_size=25, unique_by=lambda t: t[0]))
def test_symbol_table_round_trips(items: list[tuple[str, str]]) -> None:
    table = SymbolTable.build(items, taken=["arm1"])
    assert len(table) == len(items)
    symbols = [table.symbol(sid) for sid, _ in items]
    assert len(set(symbols)) == len(symbols)  # injective
    for sid, _ in items:
        sym = table.symbol(sid)
        assert SYMBOL_RE.match(sym), sym
        assert sym not in RESERVED and sym != "arm1"
        assert table.scene_id(sym) == sid  # two-way
    assert SymbolTable.build(items, taken=["arm1"]) == table  # deterministic
    assert list(table) == [(sid, table.symbol(sid)) for sid, _ in items]  # scene order kept


def test_collisions_number_every_member_and_reserved_names() -> None:
    t = SymbolTable.build([("a", "Red block"), ("b", "red  block!"), ("c", "Blue tray"), ("d", "block"),
                           ("e", "3 cups"), ("f", ""), ("g", "red_block_1")])
    assert t.symbol("a") == "red_block_1" and t.symbol("b") == "red_block_2"
    assert t.symbol("c") == "blue_tray"
    assert t.symbol("d") == "block_1"  # a type name is never a bare symbol
    assert t.symbol("e") == "o_3_cups"
    assert t.symbol("f") == "object_1"
    assert t.symbol("g") == "red_block_1_1"  # the literal tag cannot steal a numbered name


def test_slug_caps_long_tags() -> None:
    assert slug("The very long black power adapter cable") == "the_very_long_black"
    assert slug("Ünïcode Tray") == "n_code_tray"


def test_bad_entries_are_rejected() -> None:
    with pytest.raises(ValueError):
        SymbolTable([("a", "Bad Name")])
    with pytest.raises(ValueError):
        SymbolTable([("a", "x"), ("b", "x")])
