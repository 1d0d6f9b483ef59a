"""VLM annotation transport: bounded concurrency and the answer cache, against a local slow server.

The server answers every chat completion after a fixed latency (a stand-in for a remote VLM), so the
rows measure what plantorv's client layer saves, not model speed. Peer: the reference's one blocking
call per object, and an uncached rerun.
"""

from __future__ import annotations

import json
import tempfile
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import numpy as np

from bench.common import Row, timeit

LATENCY_S = 0.04


class _Handler(BaseHTTPRequestHandler):
    def log_message(self, *args: Any) -> None:
        pass

    def do_POST(self) -> None:  # noqa: N802 - http.server API
        self.rfile.read(int(self.headers.get("content-length") or 0))
        time.sleep(LATENCY_S)
        body = json.dumps({"choices": [{"message": {"content": '{"tag": "Red block", "description": "x"}'}}]}).encode()
        self.send_response(200)
        self.send_header("content-type", "application/json")
        self.send_header("content-length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


def _frame(n: int) -> tuple[Any, list[Any]]:
    from plantorv.model.camera import CameraIntrinsics
    from plantorv.model.frame import RGBDFrame
    from plantorv.model.rig import RGBDRig
    from plantorv.perception.base import FrameContext, Segment

    h, w = 240, 320
    rgb = np.random.default_rng(0).integers(0, 255, (h, w, 3), dtype=np.uint8)
    rig = RGBDRig(color=CameraIntrinsics(width=w, height=h, fx=300, fy=300, cx=160, cy=120))
    frame = RGBDFrame(rig=rig, rgb=rgb, depth=np.full((h, w), 800, np.uint16))
    ctx = FrameContext(frame=frame, depth_m=frame.depth_m(), points_camera=np.zeros((h, w, 3), np.float32),
                       labels=("Red block",))
    segs = []
    for i in range(n):
        m = np.zeros((h, w), bool)
        m[20 + 20 * (i % 8) : 36 + 20 * (i % 8), 10 + 30 * (i // 8) : 30 + 30 * (i // 8)] = True
        segs.append(Segment(mask=m))
    return ctx, segs


def run(quick: bool) -> list[Row]:
    from plantorv.perception.base import BackendOptions
    from plantorv.perception.vlm.annotators import OpenAIAnnotator

    n = 8
    ctx, segs = _frame(n)
    httpd = ThreadingHTTPServer(("127.0.0.1", 0), _Handler)
    httpd.daemon_threads = True
    threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.01}, daemon=True).start()
    url = f"http://127.0.0.1:{httpd.server_address[1]}"
    repeat = 2 if quick else 5
    rows: list[Row] = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            def annotate(concurrency: int, cache: str, cache_dir: Path) -> None:
                opts = BackendOptions(endpoint=url, model="m", api_key_env="none", concurrency=concurrency,
                                      cache_dir=cache_dir, extra={"cache": cache})
                a = OpenAIAnnotator(opts)
                a.setup()
                try:
                    a.annotate(ctx, segs)
                finally:
                    a.close()

            c = Path(tmp) / "c"
            seq = timeit(lambda: annotate(1, "off", c), repeat=repeat)
            par = timeit(lambda: annotate(4, "off", c), repeat=repeat)
            rows.append(Row("perception-net", f"openai annotate {n} masks, {LATENCY_S * 1000:.0f} ms server, concurrency 4",
                            par, "one call at a time (reference)", seq, f"{seq / par:.1f}x faster"))
            annotate(4, "on", c)  # fill the cache
            hit = timeit(lambda: annotate(4, "on", c), repeat=repeat)
            rows.append(Row("perception-net", f"openai rerun of {n} masks from the answer cache", hit,
                            "uncached rerun", par, "zero requests on the rerun"))
    finally:
        httpd.shutdown()
        httpd.server_close()
    return rows
