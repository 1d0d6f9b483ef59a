"""Knowledge layer: fact generation + grounding for 10 … 10,000 objects (time and peak memory).

Scenes are tiles of a work cell (two trays 0.3 m apart, a block in a tray, a two-block stack, a block
between the trays, a cylinder), 1 m apart, so every relation and region is exercised at every size.
ours = ``build_kb(scene)``: symbols, facts text, clingo (relations.lp) and the SymbolicState.
peer = raw clingo on the same facts text + rules: ``Control.add``, ``ground``, ``solve``, collect shown
atoms, i.e. without plantorv's symbol/derivation layer. matching/2 is inherently
O(objects x same-coloured trays) (colour has no spatial limit); everything else grounds through a
spatial hash and is linear. Memory is the tracemalloc peak (Python heap
only: clingo's C++ allocations are not visible to it).
"""

from __future__ import annotations

import math
import time
import tracemalloc
from typing import Any

from bench.common import Row


def _obj(oid: str, tag: str, color: str, shape: str, x: float, y: float, bottom: float,
         size: tuple[float, float, float]) -> dict[str, Any]:
    return {"id": oid, "tag": tag, "attributes": {"color": color, "shape": shape}, "bbox": [0, 0, 1, 1],
            "centroid_px": [0.0, 0.0], "depth_method": "ground-truth", "depth_spread_mm": 1.0,
            "position_base_m": [x, y, bottom + size[2] / 2], "size_m": list(size)}


def make_scene(n: int) -> Any:
    from plantorv.io.scenefile import scene_from_dict
    from plantorv.knowledge.vocab import COLORS

    objs: list[dict[str, Any]] = []
    side = max(1, math.ceil(math.sqrt(n / 7)))
    cell = 0
    block = (0.04, 0.04, 0.04)
    while len(objs) < n:
        cx, cy = 0.3 + (cell % side) * 1.0, (cell // side) * 1.0
        k = f"c{cell}"
        # colours cycle over the palette from cell to cell, so a block matches ~1/17 of all trays
        c = [COLORS[(cell + j) % len(COLORS)] for j in range(5)]
        objs += [
            _obj(f"{k}t1", f"{c[0]} tray", c[0], "tray", cx, cy - 0.15, 0.0, (0.16, 0.12, 0.04)),
            _obj(f"{k}t2", f"{c[1]} tray", c[1], "tray", cx, cy + 0.15, 0.0, (0.16, 0.12, 0.04)),
            _obj(f"{k}b1", f"{c[2]} block", c[2], "block", cx, cy - 0.15, 0.005, block),
            _obj(f"{k}b2", f"{c[0]} block", c[0], "block", cx - 0.2, cy, 0.0, block),
            _obj(f"{k}b3", f"{c[1]} block", c[1], "block", cx - 0.2, cy, 0.04, block),
            _obj(f"{k}b4", f"{c[3]} block", c[3], "block", cx, cy, 0.0, block),
            _obj(f"{k}c1", f"{c[4]} cup", c[4], "cylinder", cx + 0.2, cy, 0.0, (0.07, 0.07, 0.09)),
        ]
        cell += 1
    return scene_from_dict({"image_size": {"width": 640, "height": 480}, "objects": objs[:n]})


def _peer(text: str) -> int:
    import clingo

    from plantorv.knowledge.asp import rules_text

    ctl = clingo.Control(["--warn=none"])
    ctl.add("base", [], rules_text("relations.lp"))
    ctl.add("base", [], text)
    ctl.ground([("base", [])])
    count = 0
    with ctl.solve(yield_=True) as handle:
        for model in handle:
            count = len(model.symbols(shown=True))
    return count


def _measure(fn: Any, repeat: int) -> tuple[float, float]:
    """Median seconds over ``repeat`` runs, and tracemalloc peak MiB of one extra run."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    tracemalloc.start()
    try:
        fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    times.sort()
    return times[len(times) // 2], peak / 2**20


def run(quick: bool) -> list[Row]:
    from plantorv.knowledge.facts import build_kb

    sizes = (10, 100, 1000) if quick else (10, 100, 1000, 10_000)
    rows = []
    for n in sizes:
        scene = make_scene(n)
        repeat = 1 if quick or n >= 10_000 else 3
        kb = build_kb(scene)
        ours_s, ours_mb = _measure(lambda s=scene: build_kb(s), repeat)  # type: ignore[misc]
        peer_s, peer_mb = _measure(lambda t=kb.facts: _peer(t), repeat)  # type: ignore[misc]
        n_atoms = len(kb.result.atoms)
        n_match = len(kb.result.by_name("matching"))
        rows.append(Row(
            "knowledge", f"build_kb {n} objects", ours_s, "raw clingo add+ground+solve", peer_s,
            f"{n_atoms} shown atoms ({n_match} matching/2), {len(kb.state.regions)} regions; "
            f"peak {ours_mb:.1f} MiB ours / "
            f"{peer_mb:.1f} MiB peer (Python heap); {ours_s / n * 1e6:.0f} µs/object",
        ))
    return rows


if __name__ == "__main__":
    for r in run(quick=False):
        print(r)
