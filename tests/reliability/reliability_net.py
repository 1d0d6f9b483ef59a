"""A scripted HTTP server on 127.0.0.1 for service-fault tests: one scripted action per request.

It is the shared test server of tests/netserver.py (which can also stall past the client's timeout and
reset the connection in the middle of a body), with a request-number script.
"""

from __future__ import annotations

import itertools
import socket
import time
from collections.abc import Callable
from typing import Any

from tests.netserver import FakeServer, Reply, openai_chat

# The one test server (tests/netserver.py), with this suite's script shape: ``script(n, body)``.
Act = Reply
chat = openai_chat


class ScriptedServer(FakeServer):
    """``script(n, body)`` gives the action for the n-th (0-based) request; requests are recorded as
    ``{"path", "headers", "body"}`` with the headers as sent."""

    def __init__(self, script: Callable[[int, Any], Reply]) -> None:
        counter = itertools.count()
        super().__init__(lambda req: script(next(counter), req.body if isinstance(req.body, dict | list) else None))

    @property
    def requests(self) -> list[dict[str, Any]]:  # type: ignore[override]
        return [{"path": r.path, "headers": r.raw_headers, "body": r.body} for r in self.log]

    @property
    def url(self) -> str:
        return f"{super().url}/v1"


def refused_url() -> str:
    """A 127.0.0.1 URL where nothing listens (bound, then closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    time.sleep(0)
    return f"http://127.0.0.1:{port}/v1"
