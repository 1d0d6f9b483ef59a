"""The base every backend may build on: one lifecycle for every kind (segmenter, annotator, depth, goal
parser, planner, robot).

Construct ≠ connect: ``__init__`` only stores options; ``setup()`` opens what the backend needs (a model
file, an HTTP client, a connection) and ``close()`` releases it, idempotently; ``with backend:`` does both.
``check_available()`` says, without opening anything, why the backend cannot run here (None: it can).
Embedded backends have nothing to open and inherit the no-ops.
"""

from __future__ import annotations

from typing import Any, ClassVar


class Backend:
    name: ClassVar[str] = ""

    def __init__(self, options: Any = None, **_: Any) -> None:
        self.options = options

    @classmethod
    def check_available(cls) -> str | None:
        return None

    def setup(self) -> None:
        """Open what the backend needs; nothing for an embedded one."""

    def close(self) -> None:
        """Release what setup() opened; safe to call twice."""

    def __enter__(self) -> Any:
        self.setup()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
