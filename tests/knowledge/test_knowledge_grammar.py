"""Every grammar form with its expected goal atoms, and the one-line errors for bad instructions."""

from __future__ import annotations

import pytest

from plantorv.errors import (
    AbsentObjectError,
    AmbiguousReferenceError,
    ContradictoryGoalError,
    GoalError,
    UnknownWordError,
)
from plantorv.knowledge.facts import build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.model.symbolic import SymbolicState
from tests.knowledge.knowledge_catalogue import scene_state


def state(name: str) -> SymbolicState:
    return scene_state(name)


PAPER_SORT = (
    "In this scenario, a robotic arm must rearrange four objects located on a table containing a blue tray and a "
    "red tray. Initially, the orange box is inside the blue tray, while the measuring tape, black charger, and "
    "black power adapter are located on the table. The goal is to place the measuring tape and the orange box "
    "inside the red tray, and the black charger and the black power adapter inside the blue tray. The robotic arm "
    "can move an object from its current location to a target tray, with each move taking between 2 and 30 time "
    "units."
)
BETWEEN = "at_region(orange_block,between_blue_tray_red_tray)"

FORMS: list[tuple[str, str, list[str]]] = [
    # (scene, instruction, expected atoms in order)
    ("paper_colors", "put blocks in matching trays",
     ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)", "in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]),
    ("paper_colors", "Sort the objects by colour.",
     ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)", "in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]),
    ("paper_colors", "put each block in the tray of its colour",
     ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)", "in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]),
    ("paper_colors", "sort the blue blocks", ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)"]),
    ("paper_tower", "put the orange block in the blue tray", ["in(orange_block,blue_tray)"]),
    ("paper_tower", "move the red block into the red tray", ["in(red_block,red_tray)"]),
    ("paper_tower", "put the red block on the blue tray", ["in(red_block,blue_tray)"]),
    ("paper_colors",
     "place the first blue block, the first red block inside the red tray and the second blue block, "
     "the second red block inside the blue tray",
     ["in(blue_block_1,red_tray)", "in(red_block_1,red_tray)", "in(blue_block_2,blue_tray)", "in(red_block_2,blue_tray)"]),
    ("paper_tower", "stack the yellow block on the red block", ["on(yellow_block,red_block)"]),
    ("paper_tower", "stack the yellow block on the orange block on the red block",
     ["on(yellow_block,orange_block)", "on(orange_block,red_block)"]),
    ("paper_tower", "build a tower of red, orange, yellow",
     ["on(orange_block,red_block)", "on(yellow_block,orange_block)"]),
    ("paper_tower", "build a tower of the red, orange and yellow blocks from top to bottom",
     ["on(orange_block,yellow_block)", "on(red_block,orange_block)"]),
    # a tower of these blocks: its bottom comes off what it stands on, when that is not in the tower
    ("stack_of_3", "build a tower of blue, yellow", ["on(yellow_block,blue_block)", "on_table(blue_block)"]),
    ("stack_of_3", "build a tower of red, yellow", ["on(yellow_block,red_block)"]),
    ("paper_tower", "make a stack of yellow, red in the blue tray",
     ["on(red_block,yellow_block)", "in(yellow_block,blue_tray)"]),
    ("paper_tower", "put the orange block between the two trays", [BETWEEN]),
    ("paper_tower", "put the orange block in between the red tray and the blue tray", [BETWEEN]),
    ("paper_tower", "put the orange block between the red and blue trays", [BETWEEN]),
    ("paper_tower", "the yellow block in the blue tray, the red block on top of it",
     ["in(yellow_block,blue_tray)", "on(red_block,yellow_block)"]),
    ("paper_tower",
     "Place the yellow block in the blue tray, place the red block on top of it and finally place the orange "
     "block in between the two trays.",
     ["in(yellow_block,blue_tray)", "on(red_block,yellow_block)", BETWEEN]),
    ("paper_sort", PAPER_SORT,
     ["in(measuring_tape,red_tray)", "in(orange_box,red_tray)", "in(black_charger,blue_tray)",
      "in(black_power_adapter,blue_tray)"]),
    ("paper_colors", "Two blue blocks and two red blocks have to be positioned inside the corresponding blue and red trays.",
     ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)", "in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]),
    ("paper_colors", "put one red block in the red tray and the other in the blue tray",
     ["in(red_block_1,red_tray)", "in(red_block_2,blue_tray)"]),
    ("paper_colors", "put the red blocks in the blue tray and the yellow block on top of one of them",
     ["in(red_block_1,blue_tray)", "in(red_block_2,blue_tray)", "on(yellow_block,red_block_1)"]),
    ("paper_colors", "put the blue blocks on the table", ["on_table(blue_block_1)", "on_table(blue_block_2)"]),
    ("paper_colors", "put the yellow block in the red tray, then put the blue blocks in the other tray",
     ["in(yellow_block,red_tray)", "in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)"]),
    ("paper_colors", "please put the second red block into the blue tray and stack the yellow block on it",
     ["in(red_block_2,blue_tray)", "on(yellow_block,red_block_2)"]),
    ("paper_colors", "stack the blue blocks", ["on(blue_block_2,blue_block_1)"]),
    ("paper_tower", "put the orange block in the blue tray and the yellow one too",
     ["in(orange_block,blue_tray)", "in(yellow_block,blue_tray)"]),
    ("paper_tower", "put the red block on the yellow block; put the orange block on the red block",
     ["on(red_block,yellow_block)", "on(orange_block,red_block)"]),
    ("paper_colors", "put 2 red blocks in the red tray", ["in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]),
    ("paper_colors", "move the yellow cube into the red bin", ["in(yellow_block,red_tray)"]),
    ("paper_colors", "place everything in the blue tray",  # the yellow block is out of reach: left out
     ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)", "in(red_block_1,blue_tray)",
      "in(red_block_2,blue_tray)"]),
    ("paper_tower", "Could you please put the red block on top of the yellow block?", ["on(red_block,yellow_block)"]),
    ("two_red_blocks", "put the big box on the table", ["on_table(big_box)"]),
    ("two_red_blocks", "put the second red block in the red tray", ["in(red_block_2,red_tray)"]),
    ("two_red_blocks", "put the last red block on the big box", ["on(red_block_2,big_box)"]),
    ("paper_sort", "put the adapter in the red tray", ["in(black_power_adapter,red_tray)"]),
    ("paper_sort", "put the tape and the charger in the red tray",
     ["in(measuring_tape,red_tray)", "in(black_charger,red_tray)"]),
]


@pytest.mark.parametrize(("scene", "text", "expected"), FORMS)
def test_grammar_form(scene: str, text: str, expected: list[str]) -> None:
    goal = parse_instruction(text, state(scene))
    assert [str(a) for a in goal.atoms] == expected
    assert goal.parser == "grammar"
    assert len(goal.derivations) == len(goal.atoms)


def test_matching_leaves_out_objects_without_a_tray() -> None:
    goal = parse_instruction("put blocks in matching trays", state("paper_colors"))
    assert goal.left_out == ("yellow_block left out: no yellow tray",)
    assert "yellow_block left out: no yellow tray" in goal.notes
    d = goal.derivations[0]
    assert d.rule.startswith("matching") and str(d.support[0]) == "matching(blue_block_1,blue_tray)"


def test_paper_task_text_notes_the_context_sentences() -> None:
    goal = parse_instruction(PAPER_SORT, state("paper_sort"))
    assert sum(n.startswith("context sentence") for n in goal.notes) == 3
    assert goal.resolved["the orange box"] == "orange_box"


def test_already_satisfied_goals_are_notes_not_errors() -> None:
    goal = parse_instruction("put the yellow block in the red tray", state("paper_tower"))
    assert "in(yellow_block,red_tray) already holds" in goal.notes


def test_ungraspable_object_is_reported() -> None:
    s = state("two_red_blocks")
    goal = parse_instruction("put the big box in the red tray", s)
    assert any("big_box must move but is not graspable" in n for n in goal.notes)


BAD = [
    ("paper_tower", "", GoalError, "empty"),
    ("paper_tower", "   ", GoalError, "empty"),
    ("paper_tower", "frobnicate the red block", UnknownWordError, "'frobnicate'"),
    ("paper_tower", "put the shiny red block in the blue tray", UnknownWordError, "'shiny'"),
    ("paper_tower", "put the green block in the red tray", AbsentObjectError, "no green block in the scene; seen: red tray"),
    ("paper_tower", "put the red block in the purple tray", AbsentObjectError, "no purple tray"),
    ("paper_tower", "build a tower of red, blue, yellow", AbsentObjectError, "no blue object"),
    ("paper_colors", "put the red block in the red tray", AmbiguousReferenceError, "red_block_1, red_block_2"),
    ("paper_colors", "put two red blocks and the three blue blocks in the red tray", AbsentObjectError, "needs 3"),
    ("paper_colors", "put the blocks in the trays", AmbiguousReferenceError, "matching trays"),
    ("paper_tower", "put the yellow block in the red tray and in the blue tray", ContradictoryGoalError, "two places"),
    ("paper_tower", "stack the red block on the yellow block and the orange block on the yellow block",
     ContradictoryGoalError, "cannot both stand directly on yellow_block"),
    ("paper_tower", "stack the red block on the yellow block and the yellow block on the red block",
     ContradictoryGoalError, "cycle"),
    ("paper_tower", "put the red block", GoalError, "expected 'in', 'on' or 'between'"),
    ("paper_tower", "put it in the red tray", AmbiguousReferenceError, "refers to nothing"),
    ("paper_tower", "put the red block in the yellow block", AbsentObjectError, "no yellow block tray"),
    ("paper_colors", "put the yellow block in the matching tray", AbsentObjectError, "no yellow tray"),
    ("paper_tower", "put the red block between the red tray", AmbiguousReferenceError, "exactly two trays"),
    ("paper_tower", "put the red block in", GoalError, "ends before"),
    ("paper_colors", "put the blue blocks in the red tray and the yellow block on them", AmbiguousReferenceError,
     "names 2 objects"),
]


@pytest.mark.parametrize(("scene", "text", "exc", "needle"), BAD)
def test_bad_instruction(scene: str, text: str, exc: type[Exception], needle: str) -> None:
    with pytest.raises(exc) as info:
        parse_instruction(text, state(scene))
    msg = str(info.value)
    assert needle in msg, msg
    assert "\n" not in msg


def test_state_without_objects_is_a_goal_error() -> None:
    with pytest.raises(GoalError, match="no objects"):
        parse_instruction("put the red block in the blue tray", SymbolicState())


def test_unknown_parser_is_reported() -> None:
    from plantorv.errors import UnknownBackendError

    with pytest.raises(UnknownBackendError, match="grammar, llm"):
        parse_instruction("put the red block in the blue tray", state("paper_tower"), parser="oracle")


def test_between_trays_that_touch_has_no_region() -> None:
    from plantorv.io.scenefile import scene_from_dict
    from tests.knowledge.knowledge_catalogue import block, scene, tray

    s = build_state(scene_from_dict(scene([tray("t1", "red", (0.3, -0.08)), tray("t2", "blue", (0.3, 0.08)),
                                           block("b1", "green", (0.15, 0.0))])))
    assert s.regions == ()
    with pytest.raises(AbsentObjectError, match="no free space between blue_tray and red_tray"):
        parse_instruction("put the green block between the trays", s)


def test_description_and_size_words_resolve() -> None:
    from plantorv.io.scenefile import scene_from_dict
    from tests.knowledge.knowledge_catalogue import block, scene, tray

    small = block("b1", "red", (0.2, 0.0), size=(0.03, 0.03, 0.03))
    large = block("b2", "red", (0.25, 0.1), size=(0.07, 0.07, 0.05))
    large["description"] = "a wooden red cube"
    s = build_state(scene_from_dict(scene([tray("t1", "blue", (0.3, -0.15)), small, large])))
    assert [str(a) for a in parse_instruction("put the small red block in the blue tray", s).atoms] == \
        ["in(red_block_1,blue_tray)"]
    assert [str(a) for a in parse_instruction("put the big red block in the blue tray", s).atoms] == \
        ["in(red_block_2,blue_tray)"]
    assert [str(a) for a in parse_instruction("put the wooden cube in the blue tray", s).atoms] == \
        ["in(red_block_2,blue_tray)"]
