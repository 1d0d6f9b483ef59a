"""Noun phrases → scene symbols: by tag, colour, type (and synonyms), description, size and ordinal.

A phrase matches an object when every content word of the phrase is one of the object's words (tag,
description, colour, type and its synonyms, size class). "it"/"them" refer to the objects moved by
the previous clause; "the other (X)" to the X not mentioned yet. Ordinals count in scene order, which
is also the order of the numbered symbols (``red_block_1`` is "the first red block"). Size words
match the size class, or else pick the unique largest/smallest candidate ("the big red block").
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Literal

from plantorv.errors import AbsentObjectError, AmbiguousReferenceError, UnknownWordError
from plantorv.knowledge.vocab import COLORS, TYPE_NOUNS, singular, words
from plantorv.model.symbolic import ObjectSymbol, SymbolicState

Role = Literal["movable", "tray", "support", "any"]

GENERIC = frozenset({"object", "thing", "item", "one", "piece", "everything"})
SIZE_WORDS = {"small": "small", "little": "small", "tiny": "small", "large": "large", "big": "large",
              "medium": "medium"}
ORDINALS = {"first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5, "sixth": 6, "last": -1}
NUMBERS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "both": 2}
_TYPE_WORDS: dict[str, set[str]] = {}
for _noun, _typ in TYPE_NOUNS.items():
    _TYPE_WORDS.setdefault(_typ, set()).add(_noun)


@dataclass(frozen=True)
class NounPhrase:
    text: str
    words: tuple[str, ...] = ()
    plural: bool = False
    count: int | None = None
    quant: Literal["the", "a", "all"] = "the"
    ordinal: int | None = None
    other: bool = False
    pronoun: Literal["it", "them"] | None = None
    one: bool = False  # "the red one": the noun is the one of the phrase before


def object_words(o: ObjectSymbol) -> set[str]:
    ws = set(words(o.tag)) | set(words(o.description)) | _TYPE_WORDS.get(o.type, set())
    ws |= {SIZE_WORDS[w] for w in ws if w in SIZE_WORDS}  # a "big box" is also a large box
    if o.color:
        ws.add(o.color)
    if o.size_class:
        ws.add(o.size_class)
    if o.type not in ("tray", "robot"):
        ws |= GENERIC
    return ws


def _describe(o: ObjectSymbol) -> str:
    return o.tag or o.symbol.replace("_", " ")


@dataclass
class Resolver:
    """Resolves phrases against one state; remembers what was mentioned for "it" and "the other"."""

    state: SymbolicState
    mentioned: list[str] = field(default_factory=list)
    last_subjects: list[str] = field(default_factory=list)
    last_class: tuple[tuple[str, ...], Role] | None = None
    last_noun: tuple[str, ...] = ()  # the type noun of the last object moved, for "on the red one"

    def __post_init__(self) -> None:
        self._words = {o.symbol: object_words(o) for o in self.state.objects}
        self.vocabulary = set().union(*self._words.values()) if self._words else set()
        self.vocabulary |= set(COLORS) | set(TYPE_NOUNS) | GENERIC | set(SIZE_WORDS.values())

    def seen(self) -> str:
        tags: list[str] = []
        for o in self.state.objects:
            d = _describe(o)
            if d not in tags:
                tags.append(d)
        shown = ", ".join(tags[:12]) + (", ..." if len(tags) > 12 else "")
        return shown or "nothing"

    def candidates(self, ws: tuple[str, ...], role: Role) -> list[ObjectSymbol]:
        out = []
        for o in self.state.objects:
            if role == "tray" and o.type != "tray":
                continue
            if role == "movable" and o.type in ("tray", "robot"):
                continue
            if role == "support" and o.type == "robot":
                continue
            if all(w in self._words[o.symbol] for w in ws):
                out.append(o)
        return out

    def check_words(self, np: NounPhrase) -> None:
        for w in np.words:
            if w not in self.vocabulary:
                raise UnknownWordError(
                    f"unknown word {w!r} in {np.text!r}: it names no colour, type or object of the scene "
                    f"(seen: {self.seen()})"
                )

    def resolve(self, np: NounPhrase, role: Role) -> list[str]:
        """The symbols ``np`` denotes in ``role``; raises when it denotes nothing or is ambiguous."""
        if np.pronoun is not None:
            return self._pronoun(np)
        ws = np.words
        if np.other and not ws and self.last_class is not None:
            ws, role = self.last_class
        self.check_words(np)
        nouns = tuple(w for w in ws if w in TYPE_NOUNS)
        if nouns and role == "movable":
            self.last_noun = nouns
        elif np.one and self.last_noun:
            ws = ws + self.last_noun
        found = self.candidates(ws, role)
        if len(found) != 1 and any(w in ("small", "large") for w in ws):
            found = self._relative_size(ws, role) or found
        if np.other:
            found = [o for o in found if o.symbol not in self.mentioned]
        if not found:
            what = " ".join(ws) or "object"
            if role == "tray" and "tray" not in ws:
                what += " tray"
            elif not any(w in TYPE_NOUNS or w in GENERIC for w in ws) and all(w in COLORS for w in ws):
                what += " object"
            extra = " other" if np.other else ""
            raise AbsentObjectError(f"no{extra} {what} in the scene; seen: {self.seen()}")
        if role == "movable":
            self.last_class = (ws, role)
        syms = [o.symbol for o in found]
        if np.ordinal is not None:
            k = np.ordinal
            if k > len(syms):
                raise AbsentObjectError(f"{np.text!r}: the scene has only {len(syms)} ({', '.join(syms)})")
            chosen = [syms[k - 1] if k > 0 else syms[-1]]
        elif np.count is not None:
            if len(syms) < np.count:
                raise AbsentObjectError(
                    f"{np.text!r} needs {np.count}, the scene has {len(syms)}: {', '.join(syms)}"
                )
            if len(syms) > np.count:
                raise AmbiguousReferenceError(
                    f"{np.text!r}: the scene has {len(syms)} ({', '.join(syms)}); say which {np.count}"
                )
            chosen = syms
        elif np.plural or np.quant == "all":
            chosen = syms
        elif np.quant == "a":
            kinds = sorted({o.type for o in found})
            if len(kinds) > 1:  # "a blue one" among a blue tray and a blue block: never guess the kind
                raise AmbiguousReferenceError(
                    f"{np.text!r} could be a {' or a '.join(kinds)} ({', '.join(syms)}); name the kind "
                    f"(e.g. 'a {' '.join(ws) or 'red'} {kinds[0]}')"
                )
            fresh = [s for s in syms if s not in self.mentioned]
            chosen = [(fresh or syms)[0]]
        elif len(syms) == 1:
            chosen = syms
        else:
            exact = [o.symbol for o in found if " ".join(words(o.tag)) == " ".join(ws)]
            if len(exact) == 1:
                chosen = exact
            else:
                raise AmbiguousReferenceError(
                    f"{np.text!r} could be any of {', '.join(syms)}; make it precise "
                    f"(e.g. 'the first {' '.join(ws) or 'one'}', or by tag)"
                )
        for s in chosen:
            if s not in self.mentioned:
                self.mentioned.append(s)
        return chosen

    def _relative_size(self, ws: tuple[str, ...], role: Role) -> list[ObjectSymbol]:
        """ "the big red block" among red blocks: the largest (by box volume) when it is unique."""
        rest = tuple(w for w in ws if w not in ("small", "large"))
        pool = [o for o in self.candidates(rest, role) if o.size_m is not None]
        if len(pool) < 2:
            return []
        vol = {o.symbol: o.size_m[0] * o.size_m[1] * o.size_m[2] for o in pool if o.size_m is not None}
        want = max if "large" in ws else min
        best = want(vol.values())
        chosen = [o for o in pool if vol[o.symbol] == best]
        return chosen if len(chosen) == 1 else []

    def _pronoun(self, np: NounPhrase) -> list[str]:
        if not self.last_subjects:
            raise AmbiguousReferenceError(f"{np.text!r} refers to nothing mentioned before it")
        if np.pronoun == "it" and len(self.last_subjects) != 1:
            raise AmbiguousReferenceError(
                f"{np.text!r} could mean any of {', '.join(self.last_subjects)}; name the object"
            )
        if np.quant == "a":
            return [self.last_subjects[0]]
        return list(self.last_subjects)


def parse_np(tokens: list[str]) -> NounPhrase:
    """Turn the tokens of one noun phrase into a :class:`NounPhrase` (determiners, counts, ordinals)."""
    text = " ".join(tokens)
    if tokens in (["it"], ["this"], ["that"], ["this", "one"], ["that", "one"]):
        return NounPhrase(text, pronoun="it")
    if tokens in (["them"], ["they"], ["those"], ["these"], ["all", "of", "them"], ["both", "of", "them"]):
        return NounPhrase(text, pronoun="them", plural=True)
    quant: Literal["the", "a", "all"] = "the"
    count = ordinal = None
    other = singular_only = one = False
    if tokens[:2] == ["one", "of"] or tokens[:1] in (["a"], ["an"], ["any"], ["some"], ["one"]):
        quant, singular_only = "a", True
        tokens = tokens[2:] if tokens[:2] == ["one", "of"] else tokens[1:]
    if singular_only and tokens in (["them"], ["those"], ["these"]):  # "one of them"
        return NounPhrase(text, quant="a", pronoun="them")
    rest: list[str] = []
    for t in tokens:
        if t in ("the", "of", "its", "their"):
            continue
        if not rest and t in ("all", "every", "each"):
            quant = "all"
        elif not rest and t == "everything":
            quant = "all"
            rest.append("everything")
        elif not rest and t in NUMBERS and t != "one":
            count = NUMBERS[t]
        elif not rest and t.isdigit():
            count = int(t)
        elif not rest and t in ORDINALS:
            ordinal = ORDINALS[t]
        elif t in ("other", "remaining"):
            other = True
        elif t == "one" and (other or rest or ordinal is not None):
            one = one or bool(rest)  # "the red one" (not "the other one", "the first one")
            continue
        else:
            rest.append(t)
    raw = [w for t in rest for w in re.findall(r"[a-z0-9]+", t)]
    plural = not singular_only and (any(singular(w) != w for w in raw) or (count is not None and count > 1))
    ws = [SIZE_WORDS.get(w, w) for w in words(" ".join(rest))]
    return NounPhrase(text, tuple(ws), plural, count, quant, ordinal, other, one=one)
