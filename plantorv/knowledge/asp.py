"""Run clingo on fact text plus the shipped rule files and return the shown atoms as plain tuples.

Facts are passed as one text block (``Control.add``), which dependencies.md §3 measured to be faster
than building symbols through the backend API. Rule files live in :mod:`plantorv.domains`.
"""

from __future__ import annotations

import gc
import re
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cache
from importlib import resources

from plantorv.errors import KnowledgeError
from plantorv.logs import get_logger

log = get_logger("knowledge")

Term = str | int
AspAtom = tuple[str, tuple[Term, ...]]

_CONST_RE = re.compile(r"^\s*#const\s+([a-z][a-zA-Z0-9_]*)\s*=\s*(-?\d+)\s*\.", re.MULTILINE)


@cache
def rules_text(name: str) -> str:
    """The text of a shipped rule file, e.g. ``relations.lp``."""
    try:
        return resources.files("plantorv.domains").joinpath(name).read_text(encoding="utf-8")
    except (FileNotFoundError, OSError) as exc:
        raise KnowledgeError(f"rule file {name} is missing from plantorv.domains; reinstall plantorv") from exc


def default_consts(name: str = "relations.lp") -> dict[str, int]:
    """The ``#const`` tolerances a rule file declares, with their defaults."""
    return {m.group(1): int(m.group(2)) for m in _CONST_RE.finditer(rules_text(name))}


def parse_consts(items: Iterable[str], name: str = "relations.lp") -> dict[str, int]:
    """``["z_tol_mm=20"]`` → ``{"z_tol_mm": 20}``, rejecting unknown names and non-integers."""
    known = default_consts(name)
    out: dict[str, int] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or key not in known:
            raise KnowledgeError(
                f"--const {item!r}: expected NAME=INT with NAME one of {', '.join(sorted(known))}"
            )
        try:
            out[key] = int(value)
        except ValueError as exc:
            raise KnowledgeError(f"--const {item!r}: {value.strip()!r} is not an integer") from exc
    return out


@contextmanager
def no_gc() -> Iterator[None]:
    """Pause the cyclic GC while building many small objects (it would rescan them again and again)."""
    was_on = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_on:
            gc.enable()


@dataclass(frozen=True)
class AspResult:
    atoms: tuple[AspAtom, ...]
    satisfiable: bool

    def by_name(self, name: str, arity: int | None = None) -> list[tuple[Term, ...]]:
        return [a for n, a in self.atoms if n == name and (arity is None or len(a) == arity)]


def _split_args(text: str) -> list[str]:
    """Top-level comma split of an argument list, respecting parentheses and quoted strings."""
    if "(" not in text and '"' not in text:
        return text.split(",")
    out, depth, start, quoted, i = [], 0, 0, False, 0
    while i < len(text):
        c = text[i]
        if quoted:
            if c == "\\":
                i += 1
            elif c == '"':
                quoted = False
        elif c == '"':
            quoted = True
        elif c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
        elif c == "," and depth == 0:
            out.append(text[start:i])
            start = i + 1
        i += 1
    out.append(text[start:])
    return out


def _value(text: str) -> Term:
    if text.lstrip("-").isdigit():
        return int(text)
    if len(text) >= 2 and text[0] == '"' and text[-1] == '"':
        return text[1:-1].replace('\\"', '"').replace("\\\\", "\\")
    return text


def parse_atom(text: str) -> AspAtom:
    """``in(a,b)`` → ``("in", ("a", "b"))``. One ``str()`` per clingo symbol is ~6x faster than walking
    its arguments through the cffi API, which dominated large knowledge bases."""
    name, sep, rest = text.partition("(")
    if not sep:
        return name, ()
    return name, tuple(_value(a) for a in _split_args(rest[:-1]))


def solve(facts: str, rule_files: Iterable[str] = ("relations.lp",), consts: Mapping[str, int] | None = None,
          extra: str = "") -> AspResult:
    """Ground and solve ``facts`` + rule files (+ ``extra`` text); return the first model's shown atoms.

    The programs are stratified, so there is exactly one model; an unsatisfiable program means the
    rule files are broken, which is reported, not hidden.
    """
    import clingo

    args = ["--warn=none"]
    for k, v in (consts or {}).items():
        args += ["-c", f"{k}={int(v)}"]
    messages: list[str] = []
    ctl = clingo.Control(args, logger=lambda _code, msg: messages.append(msg), message_limit=5)
    try:
        for name in rule_files:
            ctl.add("base", [], rules_text(name))
        ctl.add("base", [], facts)
        if extra:
            ctl.add("base", [], extra)
        ctl.ground([("base", [])])
    except RuntimeError as exc:
        detail = " ".join(" ".join(messages).split()) or str(exc)
        raise KnowledgeError(f"clingo rejected the knowledge base: {detail}") from exc
    atoms: list[AspAtom] = []
    with ctl.solve(yield_=True) as handle:
        model = next(iter(handle), None)
        if model is not None:
            # str(model) renders every shown atom in one C call (per-symbol cffi access dominated large
            # knowledge bases); a quoted string could hold a space, then fall back to one str() each.
            text = str(model)
            texts = text.split(" ") if '"' not in text else [str(sym) for sym in model.symbols(shown=True)]
            # sorted as text (C-speed) so the output is stable whatever order clingo yields
            with no_gc():
                atoms = [parse_atom(t) for t in sorted(texts) if t]
    log.debug("clingo: %d shown atoms", len(atoms))
    return AspResult(tuple(atoms), model is not None)
