"""stdlib logging, one logger per layer (``plantorv.perception``, ``plantorv.planning``, ...)."""

from __future__ import annotations

import logging
import sys
from typing import Any

LAYERS = ("model", "io", "sim", "perception", "knowledge", "planning", "execution", "cli", "evaluation", "net")


def get_logger(layer: str) -> logging.Logger:
    """The logger of one layer; modules call this once at import time."""
    return logging.getLogger(f"plantorv.{layer}")


class _StderrHandler(logging.StreamHandler):  # type: ignore[type-arg]
    """Writes to whatever ``sys.stderr`` is at emit time (tests and tools swap it)."""

    def __init__(self) -> None:
        super().__init__()

    @property  # type: ignore[override]
    def stream(self) -> Any:
        return sys.stderr

    @stream.setter
    def stream(self, _value: Any) -> None:
        pass


def configure(verbosity: int = 0) -> None:
    """Route plantorv's loggers to stderr: warnings by default, info with -v, debug with -vv."""
    level = logging.WARNING if verbosity <= 0 else logging.INFO if verbosity == 1 else logging.DEBUG
    root = logging.getLogger("plantorv")
    root.setLevel(level)
    if not any(getattr(h, "_plantorv", False) for h in root.handlers):
        handler = _StderrHandler()
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        handler._plantorv = True  # type: ignore[attr-defined]
        root.addHandler(handler)
    root.propagate = False
