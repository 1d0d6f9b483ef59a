"""Synthetic world: time one full frame (1920×1080 colour + ArUco, 640×576 depth) of the default scene.

Peer: the same depth image ray-cast by a straightforward per-pixel Python loop (same rays, same
primitives, same slab and cylinder maths) on a small crop, extrapolated per pixel to 640×576.
"""

from __future__ import annotations

import math
import time

import numpy as np

from bench.common import Row, timeit
from plantorv.sim import geometry as g
from plantorv.sim.raycast import camera_rays, cast
from plantorv.sim.render import RenderSettings, render
from plantorv.sim.rig import default_rig
from plantorv.sim.scenes import demo_world


def _loop_depth(prims: g.Primitives, rays: np.ndarray, r: np.ndarray, o: np.ndarray, rows: range, cols: range) -> float:
    """Per-pixel Python ray cast of the table, every box and every cylinder; returns a checksum."""
    boxes = [(prims.box_center[i], prims.box_rot[i], prims.box_half[i]) for i in range(prims.box_owner.size)]
    cyls = [(prims.cyl_bottom[i], float(prims.cyl_radius[i]), float(prims.cyl_height[i])) for i in range(prims.cyl_owner.size)]
    total = 0.0
    for v in rows:
        for u in cols:
            d = r @ rays[v, u]
            if not np.all(np.isfinite(d)):
                continue
            best = -o[2] / d[2] if d[2] < 0 else math.inf
            for c, rot, half in boxes:
                ol, dl = rot.T @ (o - c), rot.T @ d
                tmin, tmax = -math.inf, math.inf
                for k in range(3):
                    if abs(dl[k]) < 1e-12:
                        if abs(ol[k]) > half[k]:
                            tmin = math.inf
                        continue
                    t1, t2 = (-half[k] - ol[k]) / dl[k], (half[k] - ol[k]) / dl[k]
                    tmin, tmax = max(tmin, min(t1, t2)), min(tmax, max(t1, t2))
                if tmax >= tmin > 0 and tmin < best:
                    best = tmin
            for b, rad, hgt in cyls:
                ox, oy = o[0] - b[0], o[1] - b[1]
                a = d[0] ** 2 + d[1] ** 2
                bb = 2 * (ox * d[0] + oy * d[1])
                disc = bb * bb - 4 * a * (ox * ox + oy * oy - rad * rad)
                if disc >= 0:
                    ts = (-bb - math.sqrt(disc)) / (2 * a)
                    if ts > 0 and b[2] <= o[2] + ts * d[2] <= b[2] + hgt and ts < best:
                        best = ts
            total += best if math.isfinite(best) else 0.0
    return total


def run(quick: bool) -> list[Row]:
    rig = default_rig()
    world = demo_world("trays")
    settings = RenderSettings(seed=0)
    t0 = time.perf_counter()
    render(world, rig, settings)  # first call also builds the per-camera ray and ground tables
    cold = time.perf_counter() - t0
    ours = timeit(lambda: render(world, rig, settings), repeat=2 if quick else 5, warmup=0)
    c0 = time.process_time()
    render(world, rig, settings)
    cpu = time.process_time() - c0  # CPU time: less sensitive to other load on a shared machine

    assert rig.depth is not None and rig.T_base_camera is not None
    t_base_depth = rig.T_base_camera @ rig.extrinsic
    prims = g.build_primitives(world)
    rays = camera_rays(rig.depth)
    n = 16 if quick else 40
    rows, cols = range(300, 300 + n), range(300, 300 + n)
    t0 = time.perf_counter()
    _loop_depth(prims, rays, t_base_depth.R, t_base_depth.t, rows, cols)
    per_px = (time.perf_counter() - t0) / (n * n)
    peer_s = per_px * rig.depth.width * rig.depth.height
    ours_depth = timeit(lambda: cast(prims, rig.depth, t_base_depth), repeat=3 if quick else 10)  # type: ignore[arg-type]
    return [
        Row("sim", "render trays: 1920x1080 rgb + aruco, 640x576 depth + GT inputs", ours,
            note=f"CPU {cpu:.2f} s; first call {cold:.2f} s (builds per-camera ray/ground tables)"),
        Row("sim", "depth 640x576 ray cast (table, 35 boxes, 1 cylinder)", ours_depth,
            peer="per-pixel Python loop", peer_s=peer_s,
            note=f"peer timed on a {n}x{n} crop, extrapolated per pixel; same rays and maths"),
    ]
