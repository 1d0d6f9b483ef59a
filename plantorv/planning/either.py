"""``(either t1 t2 …)`` types in a domain the user brings, compiled away for unified-planning.

unified-planning's PDDL reader does not parse ``either`` (PDDL 1.2 disjunctive types, common in IPC
domains). The compilation keeps every plan of the original domain, under the original names:

- in a predicate's or function's parameters, ``(either a b)`` becomes the nearest type both descend from
  (widening what a predicate may be applied to adds no plan: only actions and the initial state apply it);
- in an action's parameters, the action becomes one copy per combination of member types, named
  ``<action>__<t1>_<t2>``; :func:`compile_either` returns the copy → original map so that plans are written
  and read back with the original action names (VAL checks them against the user's own files).

``either`` anywhere else (a type's parent, a typed constant or object) is refused in one line. The texts
are re-written lower-case (PDDL names are case-insensitive).
"""

from __future__ import annotations

import itertools

from plantorv.errors import InputError
from plantorv.planning.pddl_model import Sexp, parse_sexp


def _text(x: Sexp) -> str:
    return x if isinstance(x, str) else "(" + " ".join(_text(y) for y in x) + ")"


def _is_either(x: Sexp) -> bool:
    return isinstance(x, list) and bool(x) and x[0] == "either"


def _parents(types: list[Sexp]) -> dict[str, str]:
    out: dict[str, str] = {}
    pending: list[str] = []
    i = 0
    while i < len(types):
        tok = types[i]
        if tok == "-":
            parent = types[i + 1] if i + 1 < len(types) else "object"
            if not isinstance(parent, str):
                raise InputError("an (either ...) type as a type's parent is not supported; give the type one parent",
                                 field="domain")
            out.update({p: parent for p in pending})
            pending = []
            i += 2
            continue
        if isinstance(tok, str):
            pending.append(tok)
        i += 1
    out.update({p: "object" for p in pending})
    return out


def _ancestors(t: str, parents: dict[str, str]) -> list[str]:
    chain = [t]
    while chain[-1] in parents and parents[chain[-1]] not in chain:
        chain.append(parents[chain[-1]])
    if chain[-1] != "object":
        chain.append("object")
    return chain


def _common(members: list[str], parents: dict[str, str]) -> str:
    first, *rest = [_ancestors(m, parents) for m in members]
    return next(t for t in first if all(t in r for r in rest))


def _widened(params: list[Sexp], parents: dict[str, str]) -> list[Sexp]:
    return [_common([str(m) for m in p[1:]], parents) if _is_either(p) else p for p in params]


def _copies(params: list[Sexp]) -> list[tuple[list[Sexp], tuple[str, ...]]]:
    """Each combination of member types for the ``either`` slots: (parameters, chosen member types)."""
    slots = [i for i, p in enumerate(params) if _is_either(p)]
    out = []
    for combo in itertools.product(*[[str(m) for m in params[i][1:]] for i in slots]):  # type: ignore[index]
        ps = list(params)
        for i, t in zip(slots, combo, strict=True):
            ps[i] = t
        out.append((ps, combo))
    return out


def compile_either(domain: str) -> tuple[str, dict[str, str]]:
    """The domain text without ``either`` types, and the action copy → original action name map (empty
    when the domain has no ``either``: the text is then returned as it was)."""
    if "either" not in domain.lower():
        return domain, {}
    try:
        top = parse_sexp(domain)
    except ValueError as exc:
        raise InputError(f"cannot read the domain: {exc}", field="domain") from exc
    if len(top) != 1 or not isinstance(top[0], list) or not top[0] or top[0][0] != "define":
        raise InputError("the domain is not one (define (domain ...) ...) form", field="domain")
    body = top[0]
    parents = _parents(next((s[1:] for s in body if isinstance(s, list) and s and s[0] == ":types"), []))
    names = {str(s[1]) for s in body if isinstance(s, list) and len(s) > 1 and s[0] in (":action", ":durative-action")}
    out: list[Sexp] = []
    renamed: dict[str, str] = {}
    for sec in body:
        if not isinstance(sec, list) or not sec:
            out.append(sec)
            continue
        if sec[0] in (":predicates", ":functions"):
            out.append([sec[0], *[[d[0], *_widened(d[1:], parents)] if isinstance(d, list) and d else d
                                  for d in sec[1:]]])
        elif sec[0] in (":action", ":durative-action") and ":parameters" in sec:
            i = sec.index(":parameters")
            params = sec[i + 1]
            if not isinstance(params, list) or not any(_is_either(p) for p in params):
                out.append(sec)
                continue
            for ps, combo in _copies(params):
                name = f"{sec[1]}__{'_'.join(combo)}"
                while name in names:
                    name += "_"
                names.add(name)
                renamed[name] = str(sec[1])
                out.append([sec[0], name, *sec[2:i + 1], ps, *sec[i + 2:]])
        elif sec[0] in (":constants",) and any(_is_either(x) for x in sec[1:]):
            raise InputError("an (either ...) type for a constant is not supported; give it one type", field="domain")
        else:
            out.append(sec)
    return _text(out) + "\n", renamed
