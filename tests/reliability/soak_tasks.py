"""Tasks for the varied soak: one sentence per random world, of four kinds, in the words a person uses.

Each task is chosen from the world's ground truth so the sentence asks something of the scene (a block
outside the tray it names, blocks of one colour each so "the red block" names one). Paraphrases are
drawn per run; the kind is kept so the soak can report its verified share per kind.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from plantorv.sim.world import World

KINDS = ("matching", "colour-to-tray", "stack", "tower")

MATCHING = (
    "put blocks in matching trays",
    "sort the blocks by colour",
    "place each block in the tray that matches its color",
    "tidy up: every block goes into the tray with its colour",
    "put every block into the tray of the same colour",
)
TO_TRAY = (
    "put the {c} blocks in the {t} tray",
    "move the {c} blocks to the {t} tray",
    "put all {c} blocks into the {t} tray",
    "bring every {c} block to the {t} tray",
)
TO_TRAY_ONE = (
    "put the {c} block in the {t} tray",
    "move the {c} block to the {t} tray",
    "take the {c} block and put it inside the {t} tray",
)
STACK = (
    "stack the {a} block on the {b} block",
    "put the {a} block on top of the {b} block",
    "place the {a} block on the {b} one",
    "move the {a} block onto the {b} block",
)
TOWER = (
    "build a tower of {a}, {b}, {c}",
    "make a stack of {a}, {b} and {c}",
    "build a tower of the {a}, {b} and {c} blocks",
)


@dataclass(frozen=True)
class Task:
    kind: str
    sentence: str
    colours: tuple[str, ...] = ()  # the block colours the sentence names (stack: upper, lower; tower: bottom first)
    tray: str = ""  # the tray colour it names (colour-to-tray)


def holds_in(w: World, task: Task) -> bool:
    """Does the task hold in world ``w`` (the simulator's ground truth, not a photo)?"""
    blocks = _blocks(w)
    trays = {o.color: o.id for o in w.placed if o.kind == "tray"}
    if task.kind == "matching":
        return all(trays[b.color] in w.support_chain(b.id) for b in blocks if b.color in trays)
    if task.kind == "colour-to-tray":
        return all(trays[task.tray] in w.support_chain(b.id) for b in blocks if b.color == task.colours[0])
    one = {c: next((b for b in blocks if b.color == c), None) for c in task.colours}
    if any(b is None for b in one.values()):
        return False
    chain = list(task.colours) if task.kind == "tower" else list(reversed(task.colours))  # bottom first
    return all(one[up].support == one[low].id for low, up in zip(chain, chain[1:], strict=False))  # type: ignore[union-attr]


def _blocks(w: World) -> list:  # type: ignore[type-arg]
    return [o for o in w.placed if o.kind == "block"]


def task_for(w: World, kind: str, rng: np.random.Generator) -> Task | None:
    """A sentence of ``kind`` that asks something of ``w``, or None when the world has none."""
    blocks = _blocks(w)
    trays = {o.color: o for o in w.placed if o.kind == "tray"}
    per_colour = Counter(b.color for b in blocks)
    unique = sorted(c for c, n in per_colour.items() if n == 1)
    pick = lambda options: str(options[int(rng.integers(len(options)))])  # noqa: E731
    tray_of = {b.id: w.support_chain(b.id)[-1] for b in blocks}  # a block on a block in a tray is in it
    if kind == "matching":
        if any(b.color in trays and tray_of[b.id] != trays[b.color].id for b in blocks):
            return Task(kind, pick(MATCHING))
        return None
    if kind == "colour-to-tray":
        pairs = sorted({(b.color, t) for b in blocks for t, tray in trays.items() if tray_of[b.id] != tray.id})
        if not pairs:
            return None
        c, t = pairs[int(rng.integers(len(pairs)))]
        forms = TO_TRAY if per_colour[c] > 1 else TO_TRAY_ONE
        return Task(kind, pick(forms).format(c=c, t=t), (c,), t)
    if kind == "stack":
        # "the red block" must name one block; the pair must not already be stacked that way.
        pairs = [(a, b) for a in unique for b in unique if a != b
                 and next(o for o in blocks if o.color == a).support != next(o for o in blocks if o.color == b).id]
        if not pairs:
            return None
        a, b = pairs[int(rng.integers(len(pairs)))]
        return Task(kind, pick(STACK).format(a=a, b=b), (a, b))
    if kind == "tower":
        if len(unique) < 3:
            return None
        a, b, c = (str(x) for x in rng.choice(unique, size=3, replace=False))
        return Task(kind, pick(TOWER).format(a=a, b=b, c=c), (a, b, c))
    raise ValueError(kind)


def varied_tasks(runs: int, first_seed: int = 5000) -> list[tuple[int, Task]]:
    """``runs`` (seed, task) pairs, the kinds taking turns; worlds with nothing to ask are skipped."""
    from plantorv.sim.scenes import random_world

    out: list[tuple[int, Task]] = []
    seed = first_seed
    while len(out) < runs:
        seed += 1
        kind = KINDS[len(out) % len(KINDS)]
        task = task_for(random_world(seed, 1), kind, np.random.default_rng(seed))
        if task is not None:
            out.append((seed, task))
    return out
