"""Deorder a validated time-triggered plan into the orderings execution must respect.

Two actions that ran one after the other must stay ordered when they interfere: the first produces a
condition of the second (causal link), one deletes what the other needs or produces (threat), or both
use the same arm / tray / region lock (resource). Actions that ran concurrently in the validated plan
are already known to be compatible. The orderings are transitively reduced, so execution can start an
action as soon as its direct predecessors are done and run everything else in parallel.
"""

from __future__ import annotations

from collections.abc import Sequence

from plantorv.model.plan import Ordering, PlanAction
from plantorv.model.symbolic import Atom

RESOURCE_PREDICATES = frozenset({"free", "tray_free", "region_free"})
_RANK = {"causal": 0, "resource": 1, "threat": 2}
EPS = 1e-6


_Sets = tuple[frozenset[Atom], frozenset[Atom], frozenset[Atom]]  # conditions, adds, deletes


def _interference(a: _Sets, b: _Sets) -> tuple[str, str] | None:
    """(reason, detail) when ``a`` (earlier) and ``b`` (later) must not be swapped."""
    a_cond, a_add, a_del = a
    b_cond, b_add, b_del = b
    if a_add.isdisjoint(b_cond) and a_del.isdisjoint(b_cond) and a_cond.isdisjoint(b_del) \
            and a_add.isdisjoint(b_del) and a_del.isdisjoint(b_add):
        return None  # the common case, decided without building anything
    found: list[tuple[str, str]] = []
    for atom in a_add & b_cond:
        found.append(("resource" if atom.predicate in RESOURCE_PREDICATES else "causal", str(atom)))
    for atom in (a_del & b_cond) | (a_cond & b_del) | (a_add & b_del) | (a_del & b_add):
        found.append(("resource" if atom.predicate in RESOURCE_PREDICATES else "threat", str(atom)))
    found.sort(key=lambda rd: (_RANK[rd[0]], rd[1]))
    return found[0]


def derive_orderings(actions: Sequence[PlanAction], full: Sequence[dict[str, tuple[Atom, ...]]]) -> list[Ordering]:
    """Orderings between ``actions`` (sorted by start, index = position) from their full groundings."""
    n = len(actions)
    sets = [(frozenset(f["cond"]), frozenset(f["add"]), frozenset(f["del"])) for f in full]
    edges: dict[tuple[int, int], tuple[str, str]] = {}
    for i in range(n):
        for j in range(i + 1, n):
            if actions[i].end > actions[j].start + EPS:
                continue  # they overlapped in the validated plan
            if actions[i].arm is not None and actions[i].arm == actions[j].arm:
                why = _interference(sets[i], sets[j]) or ("resource", f"arm {actions[i].arm}")
                if why[0] != "causal":
                    why = ("resource", f"arm {actions[i].arm}")
                edges[(i, j)] = why
                continue
            clash = _interference(sets[i], sets[j])
            if clash is not None:
                edges[(i, j)] = clash
    succ: list[list[int]] = [[] for _ in range(n)]
    for i, j in edges:
        succ[i].append(j)
    reach = [0] * n  # bitset of nodes reachable from i (excluding i)
    for i in range(n - 1, -1, -1):
        r = 0
        for j in succ[i]:
            r |= reach[j] | (1 << j)
        reach[i] = r
    out = []
    for i in range(n):
        for j in sorted(succ[i]):
            if any(k != j and (reach[k] >> j) & 1 for k in succ[i]):
                continue  # implied by a longer chain
            reason, detail = edges[(i, j)]
            out.append(Ordering(before=i, after=j, reason=reason, detail=detail))  # type: ignore[arg-type]
    return out
