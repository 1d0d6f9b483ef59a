"""The words people use (issue #14): "to", "take … and put it", "tidy up", "the tray that matches its colour",
"the red one" — each with the goal atoms it must give, and the sentences that must be refused rather than
read as a different goal."""

from __future__ import annotations

import pytest

from plantorv.errors import AmbiguousReferenceError, GoalError, UnknownWordError
from plantorv.knowledge.facts import build_state
from plantorv.knowledge.goals import parse_instruction
from plantorv.model.symbolic import SymbolicState
from tests.knowledge.knowledge_catalogue import scene_state


def state(name: str) -> SymbolicState:
    return scene_state(name)


MATCHED = ["in(blue_block_1,blue_tray)", "in(blue_block_2,blue_tray)", "in(red_block_1,red_tray)", "in(red_block_2,red_tray)"]

EVERYDAY: list[tuple[str, str, list[str]]] = [
    ("paper_tower", "move the orange block to the blue tray", ["in(orange_block,blue_tray)"]),
    ("paper_tower", "bring the red block to the blue tray", ["in(red_block,blue_tray)"]),
    ("paper_tower", "move the red block to the yellow block", ["on(red_block,yellow_block)"]),
    ("paper_tower", "take the red block to the table", ["on_table(red_block)"]),
    ("paper_sort", "move the orange box to the red tray", ["in(orange_box,red_tray)"]),
    ("paper_colors", "bring every blue block to the red tray", ["in(blue_block_1,red_tray)", "in(blue_block_2,red_tray)"]),
    ("paper_tower", "take the yellow block and put it onto the orange block", ["on(yellow_block,orange_block)"]),
    ("paper_tower", "pick up the red block and place it inside the blue tray", ["in(red_block,blue_tray)"]),
    ("paper_tower", "the orange block has to go into the blue tray", ["in(orange_block,blue_tray)"]),
    ("paper_colors", "place each block in the tray that matches its color", MATCHED),
    ("paper_colors", "tidy up: every block goes into the tray with its colour", MATCHED),
    ("paper_colors", "tidy up", MATCHED),
    ("paper_colors", "tidy up the table", MATCHED),
    ("paper_colors", "clean up the blue blocks", MATCHED[:2]),
    ("paper_colors", "move each block to the matching tray", MATCHED),
    ("paper_colors", "put every block into the tray of the same colour", MATCHED),
    ("paper_tower", "place the orange block on the red one", ["on(orange_block,red_block)"]),
    ("paper_tower", "put the red block on top of the yellow one", ["on(red_block,yellow_block)"]),
    ("paper_tower", "put the yellow block on the orange block, then the red one on the yellow one",
     ["on(yellow_block,orange_block)", "on(red_block,yellow_block)"]),
    ("paper_colors", "put one red block on top of a blue one", ["on(red_block_1,blue_block_1)"]),
    ("paper_tower", "stack the red block onto the orange block, then put the yellow block on top of it",
     ["on(red_block,orange_block)", "on(yellow_block,red_block)"]),
    ("paper_tower", "build a tower of red, orange, yellow from bottom to top",
     ["on(orange_block,red_block)", "on(yellow_block,orange_block)"]),
]


@pytest.mark.parametrize(("scene", "text", "expected"), EVERYDAY)
def test_everyday_form(scene: str, text: str, expected: list[str]) -> None:
    goal = parse_instruction(text, state(scene))
    assert [str(a) for a in goal.atoms] == expected


REFUSED = [
    # "a blue one" with a blue tray and a blue block in view, no noun to borrow: never guess the kind.
    ("paper_tower", "put a blue one in the red tray", "no blue"),
    ("paper_colors", "put the yellow object on a blue one", "could be a block or a tray"),
    ("paper_tower", "move the red block to", "ends before"),
    ("paper_tower", "take the red block", "expected 'in', 'on' or 'between'"),
    ("paper_tower", "tidy up the chairs", "'chairs'"),
]


@pytest.mark.parametrize(("scene", "text", "needle"), REFUSED)
def test_refused_not_guessed(scene: str, text: str, needle: str) -> None:
    with pytest.raises((GoalError, AmbiguousReferenceError, UnknownWordError)) as info:
        parse_instruction(text, state(scene))
    assert needle in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_to_after_have_is_not_a_destination() -> None:
    from plantorv.knowledge.chunks import find_relation, tokenize

    toks = tokenize("the red block needs to be put in the blue tray")
    j, rel, _ = find_relation(toks, 0)
    assert (toks[j], rel) == ("in", "in")
    toks = tokenize("put the red block next to the tray")
    assert find_relation(toks, 0)[1] is None


def test_a_sentence_the_grammar_cannot_read_goes_to_a_configured_llm() -> None:
    import json

    from tests.reliability.reliability_net import ScriptedServer, chat

    good = json.dumps({"atoms": [{"predicate": "in", "args": ["yellow_block", "blue_tray"]}], "left_out": []})
    text = "yeet the yellow block so that it ends up in the blue tray"
    with ScriptedServer(lambda n, body: chat(good)) as srv:
        goal = parse_instruction(text, state("paper_tower"), options={"endpoint": srv.url, "model": "m"})
        asked = len(srv.requests)
    assert goal.parser == "llm" and [str(a) for a in goal.atoms] == ["in(yellow_block,blue_tray)"]
    assert asked == 1 and "yeet" in json.dumps(srv.requests[0])


def test_a_sentence_read_but_not_grounded_is_refused_without_asking_the_llm() -> None:
    from tests.reliability.reliability_net import ScriptedServer, chat

    with ScriptedServer(lambda n, body: chat("{}")) as srv:
        with pytest.raises(GoalError, match="no green block"):
            parse_instruction("put the green block in the red tray", state("paper_tower"),
                              options={"endpoint": srv.url, "model": "m"})
        assert srv.requests == []


def test_without_an_llm_the_unreadable_part_is_quoted() -> None:
    with pytest.raises(UnknownWordError, match="'yeet'"):
        parse_instruction("yeet the yellow block into the blue tray", state("paper_tower"))


def test_a_bare_colour_in_a_tower_is_of_the_kind_of_the_other_items() -> None:
    from plantorv.io.scenefile import scene_from_dict
    from tests.knowledge.knowledge_catalogue import block, obj, scene, tray

    s = build_state(scene_from_dict(scene([
        tray("t", "blue", (0.30, 0.2)), block("k", "black", (0.2, 0.0)), block("p", "pink", (0.2, 0.1)),
        block("r", "red", (0.25, -0.1)), obj("c", "red cup", (0.3, -0.15), 0.0, (0.07, 0.07, 0.09), color="red",
                                            shape="cylinder")])))
    goal = parse_instruction("make a stack of black, pink and red", s)
    assert [str(a) for a in goal.atoms] == ["on(pink_block,black_block)", "on(red_block,pink_block)"]
    with pytest.raises(AmbiguousReferenceError, match="red"):
        parse_instruction("put the red one in the blue tray", s)
