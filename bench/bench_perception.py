"""Perception benchmarks: registration and segmentation + grounding against named peers, plus accuracy
of the embedded default against the synthetic ground truth.

* registration (Femto Mega rig, 640×576 → 1920×1080, sim frame) vs ``cv2.registerDepth`` on the same
  uint16 frame, and vs a straightforward per-point Python loop (run on a subset of the points and
  extrapolated to the full frame — stated in the note);
* ``geometric`` segmentation + grounding vs the reference implementation's geometric path (plane RANSAC
  + DBSCAN, ``cluster_pcd.py``: distance 0.01 m, eps 0.025 m, 30 points) run in Open3D inside
  ``.venv-bench`` when it exists; object recall (mask IoU ≥ 0.5 against the sim ground truth) is given
  next to both times;
* accuracy of the embedded default on every sim demo: recall, tag accuracy, grasp pixel / depth error.

The peer environment (kept out of the product's dependencies) is built by ``make bench`` on first use
(see the Makefile: Open3D 0.20 and the libusb-package wheel for the libusb-1.0 it needs).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.common import Row, timeit

ROOT = Path(__file__).resolve().parent.parent
PEER_PY = ROOT / ".venv-bench" / "bin" / "python"

_PEER_SCRIPT = r"""
import json, sys, time
import numpy as np
import open3d as o3d
data = np.load(sys.argv[1])
pts = data["points"].reshape(-1, 3)
ok = np.isfinite(pts[:, 2]) & (pts[:, 2] < 3.0)
idx = np.flatnonzero(ok)
t0 = time.perf_counter()
pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts[ok].astype(np.float64)))
pcd = pcd.voxel_down_sample(float(sys.argv[2])) if float(sys.argv[2]) > 0 else pcd
_, inl = pcd.segment_plane(distance_threshold=0.01, ransac_n=3, num_iterations=1000)
rest = pcd.select_by_index(inl, invert=True)
labels = np.asarray(rest.cluster_dbscan(eps=0.025, min_points=30))
dt = time.perf_counter() - t0
# Map clusters back to pixels by nearest cluster point (only for scoring, not timed).
tree = o3d.geometry.KDTreeFlann(rest)
rp = np.asarray(rest.points)
full = pts[ok]
pix = np.full(pts.shape[0], -1, np.int32)
for i in range(0, full.shape[0], 7):
    k, j, d = tree.search_knn_vector_3d(full[i], 1)
    if d[0] < 0.0001:
        pix[idx[i]] = labels[j[0]]
np.save(sys.argv[3], pix)
print(json.dumps({"time_s": dt, "clusters": int(labels.max() + 1) if labels.size else 0}))
"""


def _loop_register(depth_m: np.ndarray, rig: object, n: int) -> float:
    """The reference implementation's per-point loop on ``n`` points; returns seconds per point."""
    from plantorv.perception.registration import ray_grid

    cam_d = rig.depth_camera  # type: ignore[attr-defined]
    col = rig.color  # type: ignore[attr-defined]
    g = ray_grid(cam_d)
    r, t = rig.extrinsic.R, rig.extrinsic.t  # type: ignore[attr-defined]
    out = np.zeros((col.height, col.width))
    ys, xs = np.nonzero(np.isfinite(depth_m) & (depth_m > 0))
    sel = slice(0, min(n, ys.size))
    t0 = time.perf_counter()
    for y, x in zip(ys[sel], xs[sel], strict=True):
        z = float(depth_m[y, x])
        p = r @ np.array([g.x[y, x] * z, g.y[y, x] * z, z]) + t
        uv = col.project(p[None])[0]
        u, v = int(round(uv[0])), int(round(uv[1]))
        if 0 <= u < col.width and 0 <= v < col.height and (out[v, u] == 0 or p[2] < out[v, u]):
            out[v, u] = p[2]
    return (time.perf_counter() - t0) / max(sel.stop, 1)


def _recall_of_labels(pix: np.ndarray, truth: object, shape: tuple[int, int]) -> float:
    lab = pix.reshape(shape)
    found = 0
    objs = [g for g in truth.objects if not g.held and g.visible_px > 0]  # type: ignore[attr-defined]
    for g in objs:
        gm = g.mask.decode()
        ids, counts = np.unique(lab[gm], return_counts=True)
        best = 0.0
        for k, _c in zip(ids, counts, strict=True):
            if k < 0:
                continue
            pm = lab == k
            # Labels are sparse (every 7th point scored): compare on the scored pixels only.
            scored = lab >= 0
            inter = np.logical_and(gm, pm).sum()
            union = np.logical_or(gm & scored, pm).sum()
            best = max(best, inter / max(union, 1))
        found += best >= 0.5
    return found / max(len(objs), 1)


def run(quick: bool) -> list[Row]:
    import cv2

    from plantorv.evaluation.simscore import render_demo, score
    from plantorv.perception.base import FrameContext
    from plantorv.perception.grounding import ground
    from plantorv.perception.pipeline import make_context, perceive
    from plantorv.perception.registration import register_depth, register_frame
    from plantorv.perception.segmenters.geometric import GeometricSegmenter
    from plantorv.perception.surfaces import surface
    from plantorv.perception.table import fit_table
    from plantorv.sim.scenes import demo_names

    rows: list[Row] = []
    frame, truth, labels, source = render_demo("trays", 1.0)
    rig = frame.rig
    depth_m = frame.depth_m()
    register_depth(depth_m, rig)  # warm the ray-grid cache
    repeat = 3 if quick else 7
    ours = timeit(lambda: register_depth(depth_m, rig), repeat=repeat)
    cd, cc = rig.depth_camera, rig.color
    raw = frame.depth
    theirs = timeit(lambda: cv2.registerDepth(cd.K(), cc.K(), cc.dist_coeffs(), rig.extrinsic.matrix(), raw,
                                              (cc.width, cc.height)), repeat=repeat)
    rows.append(Row("perception", "registration 640x576->1920x1080 (float32 m, footprint splat)", ours,
                    "cv2.registerDepth (uint16)", theirs, "target <= 0.5x"))
    per_point = _loop_register(depth_m, rig, 3000 if quick else 20000)
    n_valid = int(np.isfinite(depth_m).sum())
    rows.append(Row("perception", "registration", ours, "per-point Python loop", per_point * n_valid,
                    f"loop timed on {3000 if quick else 20000} points, extrapolated to {n_valid}"))

    reg = register_frame(frame)
    seg = GeometricSegmenter()

    def geometric() -> None:
        # As the pipeline does it: surface normals, the table and its prism, segmenter, grounding.
        ctx = make_context(frame, reg.depth_m, None)
        srf = surface(ctx.points_camera, rig.color.fx, float(np.nanmedian(reg.depth_m)))
        table = fit_table(ctx.points_camera, rig.T_base_camera, srf=srf)
        ctx = FrameContext(frame=frame, depth_m=reg.depth_m, points_camera=ctx.points_camera,
                           support_plane=table.plane, table=table, over_table=table.over_table(ctx.points_camera),
                           surface=srf)
        ground(ctx, seg.segment(ctx))

    ours_seg = timeit(geometric, repeat=2 if quick else 3)
    scene = perceive(frame, labels=labels, source=source)
    rec = score(scene, truth).recall
    peer_s, peer_note = None, "peer not run: .venv-bench with open3d missing (`make bench` builds it)"
    if PEER_PY.exists():
        with tempfile.TemporaryDirectory() as tmp:
            npz = Path(tmp) / "pts.npz"
            np.savez(npz, points=reg.points_camera)
            out = Path(tmp) / "labels.npy"
            lib = str(PEER_PY.parent.parent / "lib")  # libusb-1.0 for Open3D (see the Makefile's bench peers)
            env = {**os.environ, "LD_LIBRARY_PATH": os.pathsep.join(p for p in (lib, os.environ.get("LD_LIBRARY_PATH")) if p)}
            res = subprocess.run([str(PEER_PY), "-c", _PEER_SCRIPT, str(npz), "0", str(out)],
                                 capture_output=True, text=True, timeout=900, env=env)
            if res.returncode == 0:
                info = json.loads(res.stdout.strip().splitlines()[-1])
                peer_s = float(info["time_s"])
                peer_rec = _recall_of_labels(np.load(out), truth, reg.depth_m.shape)
                peer_note = f"peer recall {peer_rec:.0%} ({info['clusters']} clusters)"
            else:
                peer_note = f"peer failed: {res.stderr.strip().splitlines()[-1] if res.stderr else res.returncode}"
    rows.append(Row("perception", "geometric segmentation + grounding, 1920x1080 'trays'", ours_seg,
                    "Open3D plane RANSAC + DBSCAN", peer_s, f"ours recall {rec:.0%}; {peer_note}; targets <= 0.2x, <= 2.0 s"))

    px: list[float] = []
    dz: list[float] = []
    for name in demo_names() if not quick else ["trays", "tower"]:
        f, tr, lb, src = render_demo(name, 1.0)
        t0 = time.perf_counter()
        sc = perceive(f, labels=lb, source=src)
        dt = time.perf_counter() - t0
        s = score(sc, tr)
        px += list(s.errors("grasp_px_err"))
        dz += list(s.errors("grasp_depth_err_mm"))
        rows.append(Row("perception", f"perceive sim:demo:{name} (embedded default)", dt, note=(
            f"recall {s.recall:.0%}, tags {s.tag_accuracy:.0%}")))
    a, b = np.asarray(px), np.asarray(dz)
    rows.append(Row("perception", "grasp point vs sim top-face centre (all demos)", None, note=(
        f"px median {np.median(a):.2f} RMSE {np.sqrt(np.mean(a**2)):.2f}; depth median {np.median(b):.2f} mm "
        f"RMSE {np.sqrt(np.mean(b**2)):.2f} mm; targets 5 px / 4 mm, 12 px / 10 mm")))
    return rows


if __name__ == "__main__":
    for r in run(quick="--quick" in sys.argv):
        print(r)
