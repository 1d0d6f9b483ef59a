"""``sim:`` source strings, written and recognised in one place: ``sim:demo:<name>``,
``sim:random:<seed>[:<n>]`` and ``sim:file:<path>`` (:func:`plantorv.sim.scenes.load_world` reads them).
A scene's provenance carries one, so the simulated robot can rebuild the world it was photographed in."""

from __future__ import annotations

from pathlib import Path

PREFIX = "sim:"


def is_sim_source(text: str | None) -> bool:
    return bool(text) and str(text).startswith(PREFIX)


def demo_source(name: str) -> str:
    return f"{PREFIX}demo:{name}"


def random_source(seed: int, index: int = 1) -> str:
    return f"{PREFIX}random:{seed}:{index}"


def file_source(path: str | Path) -> str:
    return f"{PREFIX}file:{path}"


def as_sim_source(spec: str) -> str:
    """``spec`` as a source string: a bare name is a built-in demo scene."""
    return spec if is_sim_source(spec) else demo_source(spec)
