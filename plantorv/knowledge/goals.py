"""Instruction → :class:`Goal`: the parser (grammar by default, ``llm`` opt-in) plus the goal checks.

Planning calls :func:`parse_instruction`; every failure is a one-line :class:`GoalError` subclass.
Contradictions stop here; goals already satisfied and ungraspable objects become notes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from plantorv.errors import ContradictoryGoalError, GoalError, UnreadableInstructionError
from plantorv.knowledge.checks import GoalIssue, check_goal, errors, verify
from plantorv.logs import get_logger
from plantorv.model.symbolic import Goal, SymbolicState

log = get_logger("knowledge")

__all__ = ["check_goal", "parse_instruction", "verify", "GoalIssue"]

MAX_INSTRUCTION_CHARS = 4000


def parse_instruction(instruction: str, state: SymbolicState, *, parser: str = "grammar",
                      options: Mapping[str, Any] | Any | None = None) -> Goal:
    """Goal atoms for ``instruction`` over the objects of ``state``, checked against the KB."""
    precheck_instruction(instruction, parser="llm")  # the length checks only: the grammar runs below
    text = instruction.strip()
    if not state.objects:
        raise GoalError("the scene has no objects, so no instruction can refer to anything")
    if parser == "grammar":
        try:
            goal = _grammar_goal(text, state)
        except UnreadableInstructionError as e:
            # A form the grammar cannot read goes to the LLM when one is configured; a sentence it read
            # but cannot ground (absent, ambiguous) is refused either way — the LLM would have to guess.
            if not llm_configured(options):
                raise
            log.info("the grammar cannot read %r (%s); asking the llm parser", text, e)
            goal = _backend_goal("llm", text, state, options)
    else:
        goal = _backend_goal(parser, text, state, options)
    return finish(goal, state)


def precheck_instruction(instruction: str, *, parser: str = "grammar",
                         options: Mapping[str, Any] | Any | None = None) -> None:
    """What can be refused before any photo: an empty or overlong sentence, and, for the grammar with no
    LLM to hand it to, one with no action word (no verb, relation or tower word), which no scene can
    make readable."""
    from plantorv.knowledge.chunks import RELATIONS, TOWER_WORDS, VERBS, goal_sentences, tokenize

    text = (instruction or "").strip()
    if not text:
        raise GoalError("the instruction is empty; say what to do, e.g. 'put the red block in the blue tray'")
    if len(text) > MAX_INSTRUCTION_CHARS:
        raise GoalError(f"the instruction is {len(text)} characters long; keep it under {MAX_INSTRUCTION_CHARS}")
    if parser != "grammar" or llm_configured(options):
        return
    action = VERBS | TOWER_WORDS | {phrase[0] for phrase, _ in RELATIONS}
    toks = [t for s in goal_sentences(text)[0] for t in tokenize(s)]
    if not any(t in action for t in toks):
        raise UnreadableInstructionError(
            f"cannot read {_short(text)!r}: it has no action (e.g. 'put the red block in the blue tray', "
            "'stack the red block on the blue block', 'build a tower of red, blue, green')")


def llm_configured(options: Mapping[str, Any] | Any | None) -> bool:
    """An LLM endpoint was given (flag or config file), so the grammar may hand sentences over to it."""
    if isinstance(options, Mapping):
        return bool(options.get("endpoint"))
    return bool(getattr(options, "endpoint", None))


def _backend_goal(parser: str, text: str, state: SymbolicState, options: Mapping[str, Any] | Any | None) -> Goal:
    from plantorv import registry

    cls = registry.load("goal-parser", parser)
    backend = cls(options) if options is not None else cls()
    return backend.parse(text, state)


def _grammar_goal(text: str, state: SymbolicState) -> Goal:
    from plantorv.knowledge.grammar import GrammarParser

    return GrammarParser().parse(text, state)


def finish(goal: Goal, state: SymbolicState) -> Goal:
    """Run the goal checks: raise on contradictions, record the rest as notes."""
    issues = check_goal(goal, state)
    bad = errors(issues)
    if bad:
        raise ContradictoryGoalError(f"the goal for {_short(goal.instruction)!r} cannot hold: "
                                     + "; ".join(i.message for i in bad))
    notes = list(goal.notes) + [i.message for i in issues if i.severity != "error"]
    notes += list(goal.left_out)
    log.info("goal: %s", " ".join(str(a) for a in goal.atoms))
    return goal.model_copy(update={"notes": tuple(dict.fromkeys(notes))})


def _short(text: str, n: int = 60) -> str:
    t = " ".join(text.split())
    return t if len(t) <= n else t[: n - 3] + "..."


def goal_report(goal: Goal, state: SymbolicState) -> dict[str, Any]:
    """A JSON-friendly summary: atoms, which already hold, and the issues."""
    holds = verify(goal, state)
    return {
        "instruction": goal.instruction,
        "parser": goal.parser,
        "atoms": [str(a) for a in goal.atoms],
        "already_satisfied": [str(a) for a, ok in holds.items() if ok],
        "resolved": goal.resolved,
        "notes": list(goal.notes),
    }
