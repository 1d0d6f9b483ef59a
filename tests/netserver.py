"""The one test HTTP server (issue #16): a ``ThreadingHTTPServer`` on 127.0.0.1, port 0, in a daemon thread.

A *script* turns each recorded request into a :class:`Reply`. Beyond status, body and headers a reply can
stall (``delay_s``, cut short when the server stops) or reset the connection in the middle of its body
(SO_LINGER 0 → RST), so service-fault tests and protocol tests share it.
"""

from __future__ import annotations

import json
import socket
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any
from urllib.parse import parse_qs, urlparse


@dataclass
class Request:
    method: str
    path: str
    query: dict[str, list[str]]
    headers: dict[str, str]  # lower-cased names
    body: Any
    raw_headers: dict[str, str] = field(default_factory=dict)  # as sent


@dataclass
class Reply:
    status: int = 200
    body: Any = None  # dict/list → JSON; str/bytes → raw
    headers: dict[str, str] = field(default_factory=dict)
    delay_s: float = 0.0
    reset_mid_body: bool = False


Script = Callable[[Request], Reply]


class FakeServer:
    def __init__(self, script: Script) -> None:
        self.script = script
        self.log: list[Request] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: Any) -> None:  # keep test output clean
                pass

            def _handle(self) -> None:
                n = int(self.headers.get("content-length") or 0)
                raw = self.rfile.read(n) if n else b""
                try:
                    body = json.loads(raw) if raw else None
                except ValueError:
                    body = raw.decode("utf-8", "replace")
                u = urlparse(self.path)
                req = Request(self.command, u.path, parse_qs(u.query), {k.lower(): v for k, v in self.headers.items()},
                              body, dict(self.headers))
                with outer._lock:
                    outer.log.append(req)
                reply = outer.script(req)
                if reply.delay_s:
                    outer._stop.wait(reply.delay_s)
                self._send(reply)

            def _send(self, reply: Reply) -> None:
                data = reply.body
                if isinstance(data, dict | list):
                    payload, ctype = json.dumps(data).encode(), "application/json"
                elif isinstance(data, bytes):
                    payload, ctype = data, "application/octet-stream"
                else:
                    payload, ctype = str(data or "").encode(), "text/plain"
                try:
                    self.send_response(reply.status)
                    self.send_header("content-type", ctype)
                    self.send_header("content-length", str(len(payload) + (4096 if reply.reset_mid_body else 0)))
                    for k, v in reply.headers.items():
                        self.send_header(k, v)
                    self.end_headers()
                    if reply.reset_mid_body:
                        self.wfile.write(payload[: max(1, len(payload) // 2)])
                        self.wfile.flush()
                        self.connection.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
                        self.connection.close()
                        self.close_connection = True
                        return
                    self.wfile.write(payload)
                except OSError:  # the client timed out and left
                    pass

            do_GET = _handle  # noqa: N815
            do_POST = _handle  # noqa: N815

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        # A short poll interval keeps shutdown() (and so every test) fast.
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.01}, daemon=True)

    @property
    def requests(self) -> list[Request]:
        return self.log

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.httpd.server_address[1]}"

    def __enter__(self) -> FakeServer:
        self.thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        self.httpd.shutdown()
        self.httpd.server_close()

    def posts(self, path_suffix: str = "") -> list[Request]:
        return [r for r in self.log if r.method == "POST" and r.path.endswith(path_suffix)]


def sequence(*replies: Reply, then: Reply | None = None) -> Script:
    """Replies in order, then ``then`` (or the last one) forever."""
    queue = list(replies)
    lock = threading.Lock()

    def script(_: Request) -> Reply:
        with lock:
            if queue:
                return queue.pop(0)
        return then if then is not None else replies[-1]

    return script


def openai_chat(text: str) -> Reply:
    """An OpenAI chat-completions answer whose message content is ``text``."""
    return Reply(200, {"id": "x", "object": "chat.completion",
                       "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}]})
