"""A deterministic grammar from instruction text to goal atoms (no LLM).

Sentences → clauses → ``[verb] SUBJECTS RELATION TARGETS``; clauses are separated by ``,``, ``and``,
``then``, ``finally``... Forms covered (docs/tests list every one with its expected atoms):

- put/place/move X (, Y and Z) in|into|inside (of) T            → in(X,T) ...
- put X on (top of) B / stack X on B (on C ...)                 → on(X,B), on(B,C); on a tray → in
- put X on the table                                            → on_table(X)
- put X (in) between the two trays / between T1 and T2          → at_region(X, between_T1_T2)
- put the blocks in the matching/corresponding trays, sort the objects by colour
                                                                → in(O, tray of O's colour) per object
- build/make a tower|stack|pile of A, B, C [from top to bottom] [in T]
                                                                → on(B,A), on(C,B): first = bottom
- "it"/"them" = the objects moved by the previous clause, "the other X" = the X not mentioned yet
- passive "X have to be positioned in T", and task texts with "The goal is to ..." (only the goal
  sentences are read; the others are reported in the goal's notes)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from plantorv.backend import Backend
from plantorv.errors import (
    AbsentObjectError,
    AmbiguousReferenceError,
    GoalError,
    UnknownWordError,
    UnreadableInstructionError,
)
from plantorv.knowledge.access import movable, why_not_movable
from plantorv.knowledge.chunks import (
    AUX,
    DETERMINERS,
    FILLERS,
    MATCH_WORDS,
    RELATIONS,
    SEPARATORS,
    TABLE_WORDS,
    TIDY_VERBS,
    TOPIC_VERBS,
    TOWER_WORDS,
    VERBS,
    find_relation,
    goal_sentences,
    np_list,
    read_target,
    rel_at,
    tokenize,
)
from plantorv.knowledge.resolve import NUMBERS, ORDINALS, SIZE_WORDS, NounPhrase, Resolver
from plantorv.knowledge.vocab import COLORS, TYPE_NOUNS, words
from plantorv.model.symbolic import Atom, Derivation, Goal, SymbolicState


@dataclass
class Parsed:
    atoms: list[Atom] = field(default_factory=list)
    derivations: list[Derivation] = field(default_factory=list)
    resolved: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    left_out: list[str] = field(default_factory=list)

    def add(self, atom: Atom, rule: str, phrases: tuple[str, ...] = (), support: tuple[Atom, ...] = ()) -> None:
        if atom not in self.atoms:
            self.atoms.append(atom)
            self.derivations.append(Derivation(atom=atom, rule=rule, phrases=phrases, support=support))


class Grammar:
    def __init__(self, state: SymbolicState) -> None:
        self.state = state
        self.r = Resolver(state)
        self.out = Parsed()
        self._last: tuple[str, list[NounPhrase]] | None = None  # relation and target of the last clause
        self._known = (self.r.vocabulary | VERBS | FILLERS | SEPARATORS | AUX | MATCH_WORDS | TABLE_WORDS
                       | TOWER_WORDS | DETERMINERS | set(NUMBERS) | set(ORDINALS) | set(SIZE_WORDS)
                       | {w for rel, _ in RELATIONS for w in rel} | {"tray", "trays"} | {"ones"})

    # ------------------------------------------------------------------ entry
    def parse(self, text: str) -> Parsed:
        sentences, ignored = goal_sentences(text)
        for s in ignored:
            self.out.notes.append(f"context sentence not read as a goal: {s!r}")
        for s in sentences:
            toks = tokenize(s)
            self._check_words(toks)
            part: list[str] = []
            for t in [*toks, ";"]:  # ";" separates clauses like a full stop
                if t == ";":
                    if part:
                        self._sentence(part)
                    part = []
                else:
                    part.append(t)
        if not self.out.atoms:
            raise GoalError(f"no goal in {text.strip()!r}: say what to put where (e.g. 'put the red block in the blue tray')")
        return self.out

    def _check_words(self, toks: list[str]) -> None:
        for t in toks:
            if t.isdigit() or t in self._known or words(t)[0] in self._known:
                continue
            raise UnknownWordError(
                f"unknown word {t!r}: not part of the instruction grammar and not a colour, type or object "
                f"of the scene (seen: {self.r.seen()})"
            )

    # ------------------------------------------------------------------ clauses
    def _sentence(self, toks: list[str]) -> None:
        i = 0
        while i < len(toks):
            while i < len(toks) and toks[i] in FILLERS and toks[i] not in VERBS:
                i += 1
            if i >= len(toks):
                break
            verb = toks[i] if toks[i] in VERBS else None
            if verb is not None:
                i += 1
                if i < len(toks) and toks[i] == "up" and verb in TIDY_VERBS | TOPIC_VERBS:  # "tidy up", "pick up"
                    i += 1
            if verb in TIDY_VERBS:
                i = self._tidy(toks, i)
            elif verb in ("build", "make") or (i < len(toks) and toks[i] in TOWER_WORDS) \
                    or (i + 1 < len(toks) and toks[i] in ("a", "an", "the") and toks[i + 1] in TOWER_WORDS):
                i = self._tower(toks, i)
            elif verb == "sort":
                i = self._sort(toks, i)
            else:
                i = self._move(toks, i, verb)

    def _tidy(self, toks: list[str], i: int) -> int:
        """ "tidy up" alone or with a class ("the blocks", "the table") sorts by colour; "tidy up: every
        block goes into ..." is the clause after it."""
        end = next((k for k in range(i, len(toks)) if toks[k] in (";", "then")), len(toks))
        if find_relation(toks[:end], i)[1] is not None:
            return self._move(toks, i, None)
        rest = [t for t in toks[i:end] if t not in TABLE_WORDS]
        if all(t in DETERMINERS for t in rest):
            rest = []
        subjects = np_list(rest) or [NounPhrase("the objects", ("object",), True)]
        self.r.last_subjects = self._matching(subjects, None, explicit=False)
        return end

    def _move(self, toks: list[str], i: int, verb: str | None) -> int:
        j, rel, n = find_relation(toks, i)
        if verb in TOPIC_VERBS:  # "take X and put it in T": X is what the next clause moves
            sep = next((k for k in range(i, j) if toks[k] in SEPARATORS and k + 1 < len(toks) and toks[k + 1] in VERBS), None)
            if sep is not None:
                self.r.last_subjects = self._subjects(np_list(toks[i:sep]))
                return sep
        subj_toks = [t for t in toks[i:j] if t not in AUX]  # passive: "X have to be positioned in T"
        if rel is None:
            if verb in ("stack", "pile") and subj_toks:  # "stack the red, blue and yellow blocks"
                return self._tower_items(toks, i, len(toks) if j is None else j)
            if subj_toks and self._last is not None:  # ellipsis: "... and the yellow one too"
                self.r.last_subjects = self._apply(np_list(subj_toks), *self._last)
                return j
            raise UnreadableInstructionError(
                f"expected 'in', 'on' or 'between' after {' '.join(toks[i:j]) or '(nothing)'!r} "
                f"(e.g. 'put the red block in the blue tray')"
            )
        subjects = np_list(subj_toks)
        if not subjects and self.r.last_subjects:  # "put X in A and in B": same subject again
            subjects = [NounPhrase("them" if len(self.r.last_subjects) > 1 else "it",
                                   pronoun="them" if len(self.r.last_subjects) > 1 else "it")]
        if not subjects:
            raise GoalError(f"nothing to move before {' '.join(toks[j:j + n])!r}; name the object(s)")
        k, target = read_target(toks, j + n, rel)
        moved = self._apply(subjects, rel, target)
        self._last = (rel, target)
        # "stack A on B on C": continue the chain downwards
        while rel == "on" and k < len(toks):
            j2, rel2, n2 = find_relation(toks, k, stop_at_separator=True)
            if rel2 != "on" or j2 != k:
                break
            prev = [self._one(target[0], "support")] if target else []
            k, target = read_target(toks, k + n2, "on")
            below = self._resolve_targets(target, "support")
            if prev and below:
                self._on(prev[0], below[0], (target[0].text,))
        self.r.last_subjects = moved
        return k

    def _apply(self, subjects: list[NounPhrase], rel: str, target: list[NounPhrase],
               symbols: list[str] | None = None) -> list[str]:
        """Resolve subjects against the target and emit the atoms of one clause; return the moved symbols.

        ``symbols``: the subjects already resolved (the bottom of a tower).
        """
        texts = tuple(t.text for t in target)
        if rel == "to":  # "move X to T": into a tray, onto anything else (on a tray is in, below)
            tray_words = {n for n, typ in TYPE_NOUNS.items() if typ == "tray"} | MATCH_WORDS
            rel = "in" if any(set(t.words) & tray_words for t in target) else "on"
        if rel == "in" and any(set(t.words) & MATCH_WORDS for t in target):
            colors = {w for t in target for w in t.words if w in COLORS}
            return self._matching(subjects, colors or None, explicit=True, symbols=symbols)
        tgt_words = {w for t in target for w in t.words}
        if rel == "on" and tgt_words & TABLE_WORDS:
            moved = symbols or self._subjects(subjects)
            for s in moved:
                self.out.add(Atom(predicate="on_table", args=(s,)), "put NP on the table", (self._phrase(s),))
            return moved
        if rel == "between":
            trays = self._between_trays(target)
            region = self._region(trays)
            moved = symbols or self._subjects(subjects)
            for s in moved:
                self.out.add(Atom(predicate="at_region", args=(s, region)), "put NP between NP and NP",
                             (self._phrase(s), *texts))
            return moved
        moved = symbols or self._subjects(subjects)
        if rel == "on":
            dests = self._resolve_targets(target, "support")
            if len(dests) != 1:
                raise AmbiguousReferenceError(f"'on {' and '.join(texts)}' names {len(dests)} objects; name one")
            dest = dests[0]
            for s in moved:
                if self.state.object(dest).type == "tray":
                    self.out.add(Atom(predicate="in", args=(s, dest)), "put NP on NP (a tray: in)", (self._phrase(s), texts[0]))
                else:
                    self._on(s, dest, (self._phrase(s), texts[0]))
            return moved
        dests = self._resolve_targets(target, "tray")
        if len(dests) != 1:
            raise AmbiguousReferenceError(
                f"'{' and '.join(texts)}' names {len(dests)} trays ({', '.join(dests)}); say which object goes "
                "into which tray, or say 'the matching trays'"
            )
        for s in moved:
            self.out.add(Atom(predicate="in", args=(s, dests[0])), "put NP in NP", (self._phrase(s), texts[0]))
        return moved

    def _on(self, a: str, b: str, phrases: tuple[str, ...]) -> None:
        self.out.add(Atom(predicate="on", args=(a, b)), "stack NP on NP", phrases)

    # ------------------------------------------------------------------ special forms
    def _sort(self, toks: list[str], i: int) -> int:
        end = len(toks)
        for k in range(i, len(toks)):
            if toks[k] in (";", "then") or (toks[k] == "by" and k > i) or rel_at(toks, k):
                end = k
                break
        subjects = np_list([t for t in toks[i:end] if t not in ("by",)]) or [NounPhrase("the objects", ("object",), True)]
        colors = set()
        k = end
        while k < len(toks) and toks[k] not in (";", "then"):
            if toks[k] in COLORS:
                colors.add(toks[k])
            k += 1
        self.r.last_subjects = self._matching(subjects, colors or None, explicit=False)
        return k

    def _tower(self, toks: list[str], i: int) -> int:
        while i < len(toks) and toks[i] in {"a", "an", "the"} | TOWER_WORDS:
            i += 1
        if i < len(toks) and toks[i] in ("of", "with", "from", "using"):
            i += 1
        return self._tower_items(toks, i, len(toks))

    def _tower_items(self, toks: list[str], i: int, end: int) -> int:
        order = "bottom_up"
        items: list[str] = []
        k = i
        while k < end and toks[k] != ";" and not rel_at(toks, k):
            if toks[k:k + 4] in (["from", "top", "to", "bottom"], ["from", "bottom", "to", "top"]):
                order = "top_down" if toks[k + 1] == "top" else "bottom_up"
                k += 4
                continue
            if toks[k:k + 3] in (["top", "to", "bottom"], ["bottom", "to", "top"]):
                order = "top_down" if toks[k] == "top" else "bottom_up"
                k += 3
                continue
            items.append(toks[k])
            k += 1
        nps = np_list(items)
        if len(nps) == 1 and (nps[0].plural or nps[0].count):  # "stack the blue blocks": in scene order
            nps = [NounPhrase(f"{nps[0].text} #{i + 1}", nps[0].words, ordinal=i + 1)
                   for i in range(len(self.r.resolve(nps[0], "movable")))]
        if len(nps) < 2:
            raise GoalError(f"a tower needs at least two objects, got {' '.join(items)!r}")
        syms = self._tower_symbols(nps)
        if order == "top_down":
            syms.reverse()
        if len(set(syms)) != len(syms):
            raise GoalError(f"the tower names an object twice: {', '.join(syms)}")
        for below, above in zip(syms, syms[1:], strict=False):
            self.out.add(Atom(predicate="on", args=(above, below)), "build a tower of NP, NP, ... (first = bottom)",
                         (self._phrase(above), self._phrase(below)))
        if k < end and rel_at(toks, k):
            _, rel, n = find_relation(toks, k)
            k, target = read_target(toks, k + n, rel or "in")
            self._apply([], rel or "in", target, symbols=[syms[0]])
        elif (under := next((a.args[1] for a in self.state.atoms if a.predicate == "on" and a.args[0] == syms[0]),
                            None)) is not None and under not in syms:  # a tower of these, not on what it stands on
            self.out.add(Atom(predicate="on_table", args=(syms[0],)), "build a tower of NP, ... (its bottom on the table)",
                         (self._phrase(syms[0]),))
            self.out.notes.append(f"tower: the bottom object {syms[0]} comes off {under} onto the table")
        else:
            self.out.notes.append(f"tower: the bottom object {syms[0]} stays where it is")
        self.r.last_subjects = [syms[-1]]
        return k

    def _tower_symbols(self, nps: list[NounPhrase]) -> list[str]:
        """One object per item. A bare colour that could be a block or a cup ("a tower of black, pink and
        red" beside a red cup) is of the kind every other item turned out to be; else it stays ambiguous."""
        got: dict[int, str] = {}
        deferred: list[tuple[int, NounPhrase, AmbiguousReferenceError]] = []
        for i, np in enumerate(nps):
            one = NounPhrase(np.text, np.words, False, None, "the", np.ordinal, np.other, one=np.one)
            try:
                got[i] = self.r.resolve(one, "movable")[0]
            except AmbiguousReferenceError as ambiguous:
                if any(w in TYPE_NOUNS for w in np.words):
                    raise
                deferred.append((i, one, ambiguous))
        kinds = {self.state.object(s).type for s in got.values()}
        for i, np, why in deferred:
            noun = next((n for n, t in TYPE_NOUNS.items() if {t} == kinds), None)
            if noun is None:
                raise why
            got[i] = self.r.resolve(NounPhrase(np.text, (*np.words, noun), ordinal=np.ordinal, other=np.other),
                                    "movable")[0]
        for i, np in enumerate(nps):
            self.out.resolved[np.text] = got[i]
        return [got[i] for i in range(len(nps))]

    def _matching(self, subjects: list[NounPhrase], colors: set[str] | None, explicit: bool,
                  symbols: list[str] | None = None) -> list[str]:
        moved = []
        matching: dict[str, list[str]] = {}
        for a in self.state.derived:
            if a.predicate == "matching":
                matching.setdefault(a.args[0], []).append(a.args[1])
        cands = symbols or self._subjects(subjects, graspable_only=False)
        collective = not symbols and any(_collective(np) for np in subjects)
        for s in cands:
            o = self.state.object(s)
            if colors is not None and o.color not in colors:
                self.out.left_out.append(f"{s} left out: the instruction names only {' and '.join(sorted(colors))} trays")
                continue
            trays = matching.get(s, [])
            if not o.color:
                why = f"{s} left out: no colour known"
            elif not trays:
                why = f"{s} left out: no {o.color} tray"
            elif len(trays) > 1:
                raise AmbiguousReferenceError(f"{s} matches several {o.color} trays ({', '.join(trays)}); name one")
            elif collective and not movable(self.state, s):  # "the blocks": the ones the robot can move
                why = f"{s} left out: not graspable ({why_not_movable(self.state, s)})"
            else:
                self.out.add(Atom(predicate="in", args=(s, trays[0])), "matching(O,T) → in(O,T)",
                             (self._phrase(s),), (Atom(predicate="matching", args=(s, trays[0])),))
                moved.append(s)
                continue
            if explicit and len(cands) == 1:
                raise AbsentObjectError(f"{why.replace(' left out:', ':')} in the scene; seen: {self.r.seen()}")
            self.out.left_out.append(why)
        if not moved:
            raise AbsentObjectError(f"no object has a tray of its colour ({'; '.join(self.out.left_out)})")
        return moved

    # ------------------------------------------------------------------ resolution helpers
    def _subjects(self, nps: list[NounPhrase], graspable_only: bool = True) -> list[str]:
        out: list[str] = []
        for np in nps:
            got = self.r.resolve(np, "movable")
            if graspable_only and _collective(np):
                got = self._graspable_only(np, got)
            self.out.resolved[np.text] = ",".join(got)
            out += [g for g in got if g not in out]
        return out

    def _graspable_only(self, np: NounPhrase, got: list[str]) -> list[str]:
        """A collective phrase ("each object", "the blocks") means the ones the robot can move; named
        objects ("the big box") are kept, and planning says why they cannot move."""
        keep = [g for g in got if movable(self.state, g)]
        dropped = [g for g in got if g not in keep]
        for g in dropped:
            self.out.left_out.append(f"{g} left out: not graspable ({why_not_movable(self.state, g)})")
        if not keep:
            raise GoalError(f"none of {np.text!r} can be grasped: "
                            + "; ".join(f"{g}: {why_not_movable(self.state, g)}" for g in dropped))
        return keep

    def _resolve_targets(self, nps: list[NounPhrase], role: str) -> list[str]:
        out: list[str] = []
        for np in nps:
            got = self.r.resolve(np, role)  # type: ignore[arg-type]
            self.out.resolved[np.text] = ",".join(got)
            out += [g for g in got if g not in out]
        return out

    def _one(self, np: NounPhrase, role: str) -> str:
        return self._resolve_targets([np], role)[0]

    def _between_trays(self, target: list[NounPhrase]) -> list[str]:
        nps = [NounPhrase(t.text, t.words, True, t.count, "all", t.ordinal, t.other) if t.count == 2 or t.plural
               else t for t in target]
        trays = self._resolve_targets(nps, "tray")
        if len(trays) != 2:
            names = ", ".join(trays)
            raise AmbiguousReferenceError(
                f"'between {' and '.join(t.text for t in target)}' needs exactly two trays, found {len(trays)} ({names})"
            )
        return sorted(trays)

    def _region(self, trays: list[str]) -> str:
        for reg in self.state.regions:
            if sorted(reg.refs) == trays:
                return reg.symbol
        raise AbsentObjectError(
            f"no free space between {trays[0]} and {trays[1]} (they touch, overlap or are more than 0.8 m apart)"
        )

    def _phrase(self, symbol: str) -> str:
        for k, v in self.out.resolved.items():
            if symbol in v.split(","):
                return k
        return symbol


def _collective(np: NounPhrase) -> bool:
    """ "each object", "the blocks", "everything": a class, not objects named one by one (or counted)."""
    return np.pronoun is None and np.count is None and (np.plural or np.quant == "all")


class GrammarParser(Backend):
    """Goal parser backend ``grammar`` (registry kind ``goal-parser``, the default; it has no options)."""

    def parse(self, instruction: str, state: SymbolicState) -> Goal:
        out = Grammar(state).parse(instruction)
        return Goal(instruction=instruction, atoms=tuple(out.atoms), resolved=dict(out.resolved), parser="grammar",
                    notes=tuple(out.notes), derivations=tuple(out.derivations), left_out=tuple(out.left_out))
