"""Checking a goal after acting, against a scene perceived anew.

Symbols are not stable across perceptions (``blue_block_2`` may be another block next time), so the
original goal is checked by *object class* — tag, type and colour — with counts: "both blue blocks in
the blue tray" holds only when the new scene has two blue blocks in the blue tray. An object that
perception no longer finds counts as unmet, never as "not in the goal any more".
"""

from __future__ import annotations

from collections import Counter, defaultdict

from plantorv.knowledge.track import ClassKey
from plantorv.knowledge.track import class_of as class_key
from plantorv.model.symbolic import Atom, SymbolicState


def _arg_key(state: SymbolicState, sym: str) -> ClassKey | str:
    try:
        return class_key(state.object(sym))
    except KeyError:
        return sym  # regions and other non-object symbols keep their name


def _region_key(state: SymbolicState, sym: str) -> ClassKey | str:
    for r in state.regions:
        if r.symbol == sym:
            return (r.kind, ) + tuple(str(_arg_key(state, x)) for x in r.refs)  # type: ignore[return-value]
    return _arg_key(state, sym)


def _atom_key(state: SymbolicState, atom: Atom) -> tuple[object, ...]:
    return (atom.predicate, *(_region_key(state, a) for a in atom.args))


def verify_by_class(goal_atoms: tuple[Atom, ...], before: SymbolicState, after: SymbolicState) -> tuple[dict[str, bool], list[str]]:
    """Each original goal atom → satisfied in ``after``; plus notes on objects perception lost."""
    needed: dict[tuple[object, ...], list[Atom]] = defaultdict(list)
    for a in goal_atoms:
        needed[_atom_key(before, a)].append(a)
    have = Counter(_atom_key(after, a) for a in set(after.atoms))
    result: dict[str, bool] = {}
    for key, atoms in needed.items():
        n_ok = have.get(key, 0)
        for i, a in enumerate(sorted(atoms, key=str)):
            result[str(a)] = i < n_ok
    notes = []
    # Only classes the goal speaks of: an unrelated object (or a perception artefact) vanishing from the
    # photo does not make the task fail.
    goal_classes = {k for atom_key in needed for k in atom_key[1:] if isinstance(k, tuple)}
    count_before = Counter(class_key(o) for o in before.objects if class_key(o) in goal_classes)
    count_after = Counter(class_key(o) for o in after.objects)
    for key, n in sorted(count_before.items()):
        if count_after.get(key, 0) < n:
            notes.append(f"lost sight of {n - count_after.get(key, 0)} of {n} '{key[0] or key[1]}'")
    return result, notes
