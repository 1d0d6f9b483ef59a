"""PDDL names for plan symbols: an object's symbol never collides with a PDDL keyword or a name the domain
uses (a type, predicate, function or action — ``room``, ``item``, ``stack``, ``pick_up``).

Knowledge names objects after what they are (``time``, ``goal`` and ``room`` are fine tags for a box); the
problem gives such a symbol another name (``room_1``: the first suffix no other symbol or reserved name
has), the same in domain, problem, plan text and ``plan.json`` (:attr:`Plan.pddl_names`), and plans are
read back into symbols. Symbols that collide with nothing keep their name.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

# PDDL 2.1 keywords (unified-planning's writer renames these silently, which the plan text would not).
PDDL_KEYWORDS = frozenset({
    "define", "domain", "requirements", "types", "constants", "predicates", "functions", "problem", "either",
    "number", "object", "action", "parameters", "precondition", "effect", "and", "forall", "or", "not", "imply",
    "exists", "scale-up", "scale-down", "increase", "decrease", "assign", "derived", "objects", "init", "goal",
    "when", "metric", "minimize", "maximize", "total-time", "time", "durative-action", "duration", "condition",
    "at", "over", "start", "end", "all", "constraints", "preferences", "is-violated",
})


def domain_names(problem: Any) -> set[str]:
    """Every name a unified-planning problem's domain defines (types, fluents, actions), lower case."""
    names = {t.name for t in problem.user_types} | {f.name for f in problem.fluents} | {a.name for a in problem.actions}
    return {n.lower() for n in names}


def escaped_names(symbols: Iterable[str], reserved: Iterable[str]) -> dict[str, str]:
    """Symbol → PDDL name for every symbol that needs another one (the rest keep theirs)."""
    syms = list(dict.fromkeys(symbols))
    bad = {r.lower() for r in reserved} | PDDL_KEYWORDS
    taken = bad | {s.lower() for s in syms}
    out: dict[str, str] = {}
    for s in sorted(syms):
        if s.lower() not in bad:
            continue
        k = 1
        while f"{s}_{k}".lower() in taken:
            k += 1
        out[s] = f"{s}_{k}"
        taken.add(out[s].lower())
    return out


ATTR = "plantorv_names"  # where build_problem keeps them on the unified-planning problem


def names_of(problem: Any) -> dict[str, str]:
    """The escaped names ``planning.problem.build_problem`` gave ``problem``'s objects (symbol → PDDL name)."""
    return dict(getattr(problem, ATTR, {}))
