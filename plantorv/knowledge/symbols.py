"""Stable, PDDL- and ASP-safe symbols for scene objects, and the two-way table that keeps them.

A symbol is ``[a-z][a-z0-9_]*`` built from the object's tag ("red block" → ``red_block``). When two
objects would get the same name every one of them is numbered in scene order (``red_block_1``,
``red_block_2``), so no symbol silently changes meaning when a second red block appears. Names that
are PDDL keywords, plantorv type or predicate names, or clash with arms/regions are numbered too.
The same scene always yields the same table; UP's ``PDDLWriter`` keeps a similar original↔new map.
"""

from __future__ import annotations

import re
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence

SYMBOL_RE = re.compile(r"^[a-z][a-z0-9_]*$")

# PDDL keywords, names unified-planning renames (``at``), plantorv's types and predicates, and
# constants other layers use. A tag equal to one of these gets a number instead.
RESERVED = frozenset(
    {
        "and", "or", "not", "imply", "either", "exists", "forall", "when", "at", "over", "all", "start",
        "end", "define", "domain", "problem", "object", "number", "duration", "total_time", "increase",
        "decrease", "assign", "scale_up", "scale_down", "minimize", "maximize",
        "block", "tray", "cylinder", "box", "robot", "unknown", "location", "region", "arm", "table",
        "in", "on", "on_table", "clear", "at_region", "holding", "free", "hand_empty", "arm_free",
    }
)

_MAX_WORDS = 4
_MAX_LEN = 40


def slug(text: str) -> str:
    """The unnumbered base name of a tag: lower case words joined by ``_``, starting with a letter."""
    words = re.findall(r"[a-z0-9]+", text.lower())[:_MAX_WORDS]
    base = "_".join(words)[:_MAX_LEN].strip("_")
    if not base:
        return "object"
    if not base[0].isalpha():
        base = f"o_{base}"
    return base


class SymbolTable:
    """Two-way map between scene ids and symbols; built once, read-only afterwards."""

    def __init__(self, pairs: Iterable[tuple[str, str]] = ()) -> None:
        self._by_id: dict[str, str] = {}
        self._by_symbol: dict[str, str] = {}
        for scene_id, symbol in pairs:
            self._add(scene_id, symbol)

    def _add(self, scene_id: str, symbol: str) -> None:
        if not SYMBOL_RE.match(symbol):
            raise ValueError(f"symbol {symbol!r} is not [a-z][a-z0-9_]*")
        if scene_id in self._by_id or symbol in self._by_symbol:
            raise ValueError(f"duplicate entry {scene_id!r} ↔ {symbol!r}")
        self._by_id[scene_id] = symbol
        self._by_symbol[symbol] = scene_id

    @classmethod
    def build(cls, items: Sequence[tuple[str, str]], taken: Iterable[str] = ()) -> SymbolTable:
        """Name ``(scene_id, tag)`` items, in order; ``taken`` are symbols already used elsewhere."""
        taken_set = set(taken)
        bases = [slug(tag) for _, tag in items]
        groups: dict[str, list[int]] = defaultdict(list)
        for i, b in enumerate(bases):
            groups[b].append(i)
        names: list[str] = [""] * len(items)
        used = set(taken_set)

        def number(base: str, idx: list[int]) -> None:
            n = 0
            for i in idx:
                while True:
                    n += 1
                    cand = f"{base}_{n}"
                    if cand not in used:
                        break
                names[i] = cand
                used.add(cand)

        # Colliding and reserved bases are numbered first (in scene order), so a numbered name never
        # depends on whether some other tag happens to spell it; unique bases then keep their name.
        for base, idx in groups.items():
            if len(idx) > 1 or base in RESERVED or base in taken_set:
                number(base, idx)
        for base, idx in groups.items():
            if not names[idx[0]]:
                if base in used:
                    number(base, idx)
                else:
                    names[idx[0]] = base
                    used.add(base)
        return cls(zip((sid for sid, _ in items), names, strict=True))

    def symbol(self, scene_id: str) -> str:
        return self._by_id[scene_id]

    def scene_id(self, symbol: str) -> str:
        return self._by_symbol[symbol]

    def __contains__(self, symbol: object) -> bool:
        return symbol in self._by_symbol

    def __len__(self) -> int:
        return len(self._by_id)

    def __iter__(self) -> Iterator[tuple[str, str]]:
        """``(scene_id, symbol)`` pairs in insertion (scene) order."""
        return iter(self._by_id.items())

    def symbols(self) -> list[str]:
        return list(self._by_symbol)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, SymbolTable) and list(self) == list(other)

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return f"SymbolTable({dict(self._by_id)!r})"
