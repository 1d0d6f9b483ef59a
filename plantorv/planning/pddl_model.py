"""A fast reader for the PDDL subset of the shipped domains, building the unified-planning model directly.

unified-planning's ``PDDLReader`` builds a pyparsing grammar and walks it (0.1-0.4 s per domain on a
2-core machine, more under load) — a large share of a ``plantorv plan`` run. The shipped domains use
a small, fixed subset: flat types, boolean predicates, real functions, durative actions with a fixed
duration ``(= ?duration (f ?x ...))``, conditions ``at start`` / ``at end`` / ``over all`` and timed
add/delete effects. This module reads exactly that subset (anything else is a ``ValueError``) and
makes the same model the stock reader makes; ``tests/planning`` checks that both write the same PDDL.
"""

from __future__ import annotations

import re
from collections import OrderedDict
from typing import Any

Sexp = str | list["Sexp"]

_TOKEN = re.compile(r"\(|\)|[^\s()]+")


def parse_sexp(text: str) -> list[Sexp]:
    """The top-level s-expressions of ``text`` (``;`` comments removed, names lower-cased)."""
    stack: list[list[Sexp]] = [[]]
    for line in text.splitlines():
        for tok in _TOKEN.findall(line.split(";", 1)[0]):
            if tok == "(":
                stack.append([])
            elif tok == ")":
                if len(stack) == 1:
                    raise ValueError("unbalanced ')' in PDDL")
                done = stack.pop()
                stack[-1].append(done)
            else:
                stack[-1].append(tok.lower())
    if len(stack) != 1:
        raise ValueError("unbalanced '(' in PDDL")
    return stack[0]


def _typed(items: list[Sexp]) -> list[tuple[str, str]]:
    """``?a ?b - t ?c - u`` → [(a, t), (b, t), (c, u)] (names without '?')."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    i = 0
    while i < len(items):
        tok = items[i]
        if not isinstance(tok, str):
            raise ValueError(f"unexpected list in a typed list: {tok}")
        if tok == "-":
            type_name = items[i + 1]
            if not isinstance(type_name, str):
                raise ValueError("only simple types are supported")
            out += [(n, type_name) for n in pending]
            pending = []
            i += 2
            continue
        pending.append(tok.lstrip("?"))
        i += 1
    if pending:
        raise ValueError(f"untyped names {pending} (the domains are typed)")
    return out


def read_domain(text: str, environment: Any = None) -> Any:
    """A ``unified_planning.model.Problem`` holding the domain in ``text``."""
    from unified_planning.environment import get_environment
    from unified_planning.model import DurativeAction, EndTiming, Fluent, Problem, StartTiming
    from unified_planning.model.timing import ClosedTimeInterval

    env = environment or get_environment()
    tm, em = env.type_manager, env.expression_manager
    (define,) = parse_sexp(text)
    if not isinstance(define, list) or define[0] != "define":
        raise ValueError("expected (define (domain NAME) ...)")
    head = define[1]
    assert isinstance(head, list) and head[0] == "domain"
    problem = Problem(str(head[1]), env, initial_defaults={tm.BoolType(): em.FALSE()})
    types: dict[str, Any] = {}
    fluents: dict[str, Any] = {}
    for section in define[2:]:
        if not isinstance(section, list) or not section:
            raise ValueError(f"unexpected domain section {section}")
        key = section[0]
        if key == ":requirements":
            continue
        if key == ":types":
            for name in section[1:]:
                if not isinstance(name, str) or name == "-":
                    raise ValueError("only flat :types are supported")
                types[name] = tm.UserType(name, None)
                problem._add_user_type(types[name])
        elif key in (":predicates", ":functions"):
            value_type = tm.BoolType() if key == ":predicates" else tm.RealType()
            for decl in section[1:]:
                assert isinstance(decl, list) and isinstance(decl[0], str)
                params = OrderedDict((n, types[t]) for n, t in _typed(decl[1:]))
                fluents[decl[0]] = Fluent(decl[0], value_type, params, env)
                problem.add_fluent(fluents[decl[0]])
        elif key == ":durative-action":
            problem.add_action(_action(section, types, fluents, env, DurativeAction, StartTiming, EndTiming,
                                       ClosedTimeInterval))
        else:
            raise ValueError(f"unsupported domain section {key}")
    return problem


def _action(section: list[Sexp], types: dict[str, Any], fluents: dict[str, Any], env: Any, DurativeAction: Any,  # noqa: N803
            StartTiming: Any, EndTiming: Any, ClosedTimeInterval: Any) -> Any:  # noqa: N803
    name = section[1]
    fields = {section[i]: section[i + 1] for i in range(2, len(section) - 1, 2)}
    raw_params = fields[":parameters"]
    assert isinstance(name, str) and isinstance(raw_params, list)
    params = OrderedDict((n, types[t]) for n, t in _typed(raw_params))
    act = DurativeAction(name, params, env)
    em = env.expression_manager

    def term(x: Sexp) -> Any:
        if not isinstance(x, list) or not isinstance(x[0], str) or x[0] not in fluents:
            raise ValueError(f"{name}: expected an atom, got {x}")
        return em.FluentExp(fluents[x[0]], [act.parameter(str(a).lstrip("?")) for a in x[1:]])

    duration = fields[":duration"]
    if not (isinstance(duration, list) and duration[:2] == ["=", "?duration"]):
        raise ValueError(f"{name}: only (= ?duration (f ...)) durations are supported")
    act.set_fixed_duration(term(duration[2]))
    for cond in _conjuncts(fields.get(":condition", [])):
        when, body = cond[0], cond[-1]
        negated = isinstance(body, list) and body[0] == "not"
        exp = em.Not(term(body[1])) if negated else term(body)
        if cond[:2] == ["at", "start"]:
            act.add_condition(StartTiming(), exp)
        elif cond[:2] == ["at", "end"]:
            act.add_condition(EndTiming(), exp)
        elif cond[:2] == ["over", "all"]:
            act.add_condition(ClosedTimeInterval(StartTiming(), EndTiming()), exp)
        else:
            raise ValueError(f"{name}: unsupported condition {when}")
    for eff in _conjuncts(fields.get(":effect", [])):
        body = eff[-1]
        timing = StartTiming() if eff[:2] == ["at", "start"] else EndTiming() if eff[:2] == ["at", "end"] else None
        if timing is None:
            raise ValueError(f"{name}: effects must be timed (at start / at end)")
        if isinstance(body, list) and body[0] == "not":
            act.add_effect(timing, term(body[1]), False)
        else:
            act.add_effect(timing, term(body), True)
    return act


def _conjuncts(x: Sexp) -> list[list[Sexp]]:
    if not isinstance(x, list) or not x:
        return []
    if x[0] == "and":
        return [c for c in x[1:] if isinstance(c, list)]
    return [x]
