"""A scripted HTTP server on 127.0.0.1 for service-fault tests: one scripted action per request.

Beyond status codes and bodies it can stall past the client's timeout and reset the connection in the
middle of a body (SO_LINGER 0 → RST), which the perception test server does not do.
"""

from __future__ import annotations

import json
import socket
import struct
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any


@dataclass
class Act:
    status: int = 200
    body: Any = None  # dict/list → JSON, str/bytes raw
    headers: dict[str, str] = field(default_factory=dict)
    delay_s: float = 0.0
    reset_mid_body: bool = False


def chat(text: str) -> Act:
    """An OpenAI chat-completions answer whose message content is ``text``."""
    return Act(200, {"id": "x", "object": "chat.completion",
                     "choices": [{"index": 0, "message": {"role": "assistant", "content": text},
                                  "finish_reason": "stop"}]})


class ScriptedServer:
    """``script(n, body)`` gives the action for the n-th (0-based) request; requests are recorded."""

    def __init__(self, script: Callable[[int, Any], Act]) -> None:
        self.script = script
        self.requests: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:
                pass

            def do_POST(self) -> None:  # noqa: N802
                n = int(self.headers.get("content-length") or 0)
                raw = self.rfile.read(n) if n else b""
                try:
                    body = json.loads(raw) if raw else None
                except ValueError:
                    body = None
                with outer._lock:
                    index = len(outer.requests)
                    outer.requests.append({"path": self.path, "headers": dict(self.headers), "body": body})
                act = outer.script(index, body)
                if act.delay_s:
                    outer._stop.wait(act.delay_s)
                data = act.body
                payload = json.dumps(data).encode() if isinstance(data, dict | list) else (
                    data if isinstance(data, bytes) else str(data or "").encode())
                try:
                    self.send_response(act.status)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(len(payload) if not act.reset_mid_body else len(payload) + 4096))
                    for k, v in act.headers.items():
                        self.send_header(k, v)
                    self.end_headers()
                    if act.reset_mid_body:
                        self.wfile.write(payload[: max(1, len(payload) // 2)])
                        self.wfile.flush()
                        self.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                        self.connection.close()
                        self.close_connection = True
                        return
                    self.wfile.write(payload)
                except OSError:  # the client gave up first
                    pass

            do_GET = do_POST  # noqa: N815

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.01}, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"

    def __enter__(self) -> ScriptedServer:
        self.thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        self.httpd.shutdown()
        self.httpd.server_close()


def refused_url() -> str:
    """A 127.0.0.1 URL where nothing listens (bound, then closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    time.sleep(0)
    return f"http://127.0.0.1:{port}/v1"
