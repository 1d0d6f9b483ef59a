"""Instruction text → tokens, sentences and noun-phrase chunks: the lexical half of the grammar.

Keyword sets (verbs, relations, separators, fillers) and the helpers that cut a clause into its
subject list, relation and target phrases. :mod:`plantorv.knowledge.grammar` builds atoms from them.
"""

from __future__ import annotations

import re

from plantorv.errors import UnreadableInstructionError
from plantorv.knowledge.resolve import NUMBERS, ORDINALS, SIZE_WORDS, NounPhrase, parse_np
from plantorv.knowledge.vocab import COLORS, TYPE_NOUNS, words

VERBS = frozenset({
    "put", "place", "move", "set", "drop", "stack", "bring", "transfer", "position", "carry", "lay", "insert",
    "deposit", "relocate", "sort", "build", "make", "arrange", "get", "pile", "take", "tidy", "clean",
    "organize", "organise", "pick", "grab",
})
# Verbs that name what the next clause moves ("take the red block and put it in the tray").
TOPIC_VERBS = frozenset({"take", "pick", "grab", "get"})
# Verbs that, alone, mean "put everything where its colour says" ("tidy up", "tidy up the blocks").
TIDY_VERBS = frozenset({"tidy", "clean", "organize", "organise"})
FILLERS = frozenset({"please", "then", "finally", "now", "next", "afterwards", "also", "lastly", "first",
                     "and", "after", "that", "so", "can", "you", "could", "would", ","})
SEPARATORS = frozenset({",", "and", "then", "finally", "next", "afterwards", "lastly", "also", ";"})
AUX = frozenset({"have", "has", "had", "to", "be", "must", "should", "need", "needs", "are", "is", "were",
                 "will", "shall", "positioned", "placed", "put", "moved", "stacked", "sorted", "brought",
                 "transferred", "set", "dropped", "go", "goes"})
MATCH_WORDS = frozenset({"matching", "corresponding", "respective", "same", "own", "color", "colored", "match",
                         "matched"})
TABLE_WORDS = frozenset({"table", "tabletop", "surface"})
TOWER_WORDS = frozenset({"tower", "stack", "pile"})
DETERMINERS = frozenset({"the", "a", "an", "of", "its", "their", "any", "some", "all", "every", "each",
                         "other", "remaining", "one", "it", "them", "they", "this", "these", "those", "both",
                         "by", "with", "from", "using", "bottom", "top", "up", "down", "in", "on", "at"})
# Longest first: "in between" before "in", "on top of" before "on".
RELATIONS: tuple[tuple[tuple[str, ...], str], ...] = (
    (("in", "between"), "between"), (("on", "top", "of"), "on"), (("inside", "of"), "in"),
    (("in", "to"), "in"), (("on", "to"), "on"), (("into",), "in"), (("inside",), "in"), (("within",), "in"),
    (("in",), "in"), (("onto",), "on"), (("atop",), "on"), (("upon",), "on"), (("on",), "on"),
    (("between",), "between"), (("to",), "to"),
)
# "to" is a destination ("move X to the red tray") except in "have to be", "next to", "top to bottom".
_NOT_TO_BEFORE = frozenset({"have", "has", "had", "need", "needs", "ought", "want", "wants", "next", "close",
                            "top", "bottom", "going", "used", "is", "are"})
_NOT_TO_AFTER = frozenset({"be", "go", "goes", "get", "bottom", "top"})
_GOAL_MARKER = re.compile(r"\b(?:the\s+|our\s+|your\s+)?(?:goal|task|aim|objective)\s+(?:is|was|will\s+be)\s+to\b")


_DROP = frozenset({"please", "kindly", "too", "carefully", "gently"})


def tokenize(text: str) -> list[str]:
    t = text.lower().replace("colour", "color").replace("-", " ").replace("as well", " ")
    return [w for w in re.findall(r"[a-z0-9]+|[,;]", t) if w not in _DROP]


def goal_sentences(text: str) -> tuple[list[str], list[str]]:
    """The sentences to parse and the ones ignored as context (only when a goal marker is present)."""
    sentences = [s.strip() for s in re.split(r"(?<=[.!?])\s+|\n+", text.strip()) if s.strip()]
    marked = [s for s in sentences if _GOAL_MARKER.search(s.lower())]
    if not marked:
        return [s.rstrip(".!?") for s in sentences], []
    keep = [s.lower()[_GOAL_MARKER.search(s.lower()).end():].rstrip(".!?") for s in marked]  # type: ignore[union-attr]
    return keep, [s for s in sentences if s not in marked]


def _relation_here(toks: list[str], k: int, phrase: tuple[str, ...]) -> bool:
    if tuple(toks[k:k + len(phrase)]) != phrase:
        return False
    if phrase == ("to",):
        before = toks[k - 1] if k > 0 else ""
        after = toks[k + 1] if k + 1 < len(toks) else ""
        return before not in _NOT_TO_BEFORE and after not in _NOT_TO_AFTER and after not in VERBS
    return True


def rel_at(toks: list[str], k: int) -> int:
    for phrase, _ in RELATIONS:
        if _relation_here(toks, k, phrase):
            return len(phrase)
    return 0


def find_relation(toks: list[str], i: int, stop_at_separator: bool = False) -> tuple[int, str | None, int]:
    for k in range(i, len(toks)):
        if stop_at_separator and toks[k] in SEPARATORS:
            break
        if toks[k] == ";":
            return k, None, 0
        for phrase, rel in RELATIONS:
            if _relation_here(toks, k, phrase):
                return k, rel, len(phrase)
    return len(toks), None, 0


def has_noun(tokens: list[str]) -> bool:
    if parse_np(tokens).pronoun is not None:
        return True
    return any(w in TYPE_NOUNS or w in TABLE_WORDS or (w not in COLORS and w not in DETERMINERS
               and w not in MATCH_WORDS and w not in SIZE_WORDS and w not in NUMBERS and w not in ORDINALS)
               for w in words(" ".join(tokens)))


def read_target(toks: list[str], k: int, rel: str) -> tuple[int, list[NounPhrase]]:
    """Read the target phrase(s) after a relation; "and" joins targets only where one is incomplete."""
    parts: list[list[str]] = [[]]
    while k < len(toks):
        t = toks[k]
        if t in SEPARATORS or rel_at(toks, k) and parts[-1]:
            incomplete = not has_noun(parts[-1])
            pair_needed = rel == "between" and len(parts) == 1 and not is_pair(parts[0])
            new_clause = k + 1 < len(toks) and (toks[k + 1] in VERBS or toks[k + 1] in SEPARATORS)
            if t in (",", "and") and parts[-1] and (incomplete or pair_needed) and not new_clause:
                parts.append([])
                k += 1
                continue
            break
        parts[-1].append(t)
        k += 1
    nps = distribute([parse_np(p) for p in parts if p])
    if not nps:
        raise UnreadableInstructionError(f"the instruction ends before saying where ({' '.join(toks[max(0, k - 3):k])!r} ...)")
    return k, nps


def is_pair(tokens: list[str]) -> bool:
    return bool({"two", "both"} & set(tokens)) or any(w.endswith("s") and w not in ("its",) for w in tokens)


def np_list(tokens: list[str]) -> list[NounPhrase]:
    parts: list[list[str]] = [[]]
    for t in tokens:
        if t in (",", "and"):
            if parts[-1]:
                parts.append([])
            continue
        parts[-1].append(t)
    return distribute([parse_np(p) for p in parts if p])


def distribute(nps: list[NounPhrase]) -> list[NounPhrase]:
    """ "the red, blue and yellow blocks": bare adjectives borrow the last phrase's noun (and number)."""
    if len(nps) < 2:
        return nps
    last = nps[-1]
    noun = [w for w in last.words if w in TYPE_NOUNS or w in ("tray",) or w not in COLORS and w not in SIZE_WORDS.values()
            and w not in MATCH_WORDS]
    if not noun:
        return nps
    out = []
    for np in nps[:-1]:
        if np.pronoun is None and np.words and all(w in COLORS or w in SIZE_WORDS.values() or w in MATCH_WORDS
                                                   for w in np.words):
            out.append(NounPhrase(np.text, np.words + tuple(noun), last.plural and last.count is None, None,
                                  np.quant, np.ordinal, np.other, one=np.one))
        else:
            out.append(np)
    return [*out, last]
