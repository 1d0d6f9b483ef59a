"""hemmed/frees/opens on hand-made scenes (poses as execution's belief starts them): one neighbour at a finger's gap hems an elongated block and
frees it when moved; two, one each side, free it only together; what stands on a block does not hem it (it leaves first); far neighbours
hem nothing."""

from __future__ import annotations

from plantorv.io.scenefile import scene_from_dict
from plantorv.knowledge.facts import build_state
from tests.knowledge.knowledge_catalogue import block, scene, tray

LONG = (0.06, 0.035, 0.04)


def _access(objects: list) -> set[str]:  # type: ignore[type-arg]
    from plantorv.cli.access import state_with_access

    sc = scene_from_dict(scene(objects))
    state = state_with_access(sc, build_state(sc))
    return {str(a) for a in state.derived if a.predicate in ("hemmed", "frees", "opens")}


def test_one_neighbour_at_a_fingers_gap_hems_and_frees() -> None:
    got = _access([tray("t", "red", (0.30, 0.20)), block("e", "orange", (0.22, 0.0), size=LONG),
                   block("n", "white", (0.22, 0.0175 + 0.012 + 0.02))])
    assert got == {"hemmed(orange_block)", "frees(white_block,orange_block)"}


def test_far_neighbours_hem_nothing() -> None:
    assert _access([tray("t", "red", (0.30, 0.20)), block("e", "orange", (0.22, 0.0), size=LONG),
                    block("n", "white", (0.22, 0.09))]) == set()


def test_what_stands_on_a_block_does_not_hem_it() -> None:
    got = _access([tray("t", "red", (0.30, 0.20)), block("e", "orange", (0.22, 0.0), size=LONG),
                   block("top", "white", (0.22, 0.0), bottom=0.04)])
    assert got == set()


def test_between_two_neighbours_only_moving_both_frees_it_in_either_order() -> None:
    gap = 0.0175 + 0.012 + 0.02
    got = _access([tray("t", "red", (0.30, 0.20)), block("e", "orange", (0.22, 0.0), size=LONG),
                   block("n", "white", (0.22, gap)), block("s", "green", (0.22, -gap))])
    assert got == {"hemmed(orange_block)", "opens(green_block,white_block,orange_block)",
                   "opens(white_block,green_block,orange_block)"}
