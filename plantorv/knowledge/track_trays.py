"""Blocks of one class the robot left in a tray, seen as one mask after acting.

From a camera looking down at 35–60°, a block behind another in the line of sight shows its top just
above the front one's, and the two masks touch: the photo then holds one long "yellow block" where the
robot put two. The robot's record (the plan's final ``in(P, T)``) says how many of that class it left in
the tray, so the contradiction is seen, and the measured footprint settles it:

- the photo has fewer objects of class ``K`` in tray ``T`` than the record, and fewer of ``K`` overall;
- one object of ``K`` in ``T`` is one block wide, one block high and as long as two of the record's
  blocks end to end with up to :data:`MAX_GAP_M` between them, too long to be one of them;
- then it is two: cut along its long side, each part with one known block's footprint and height,
  centred on the end of the outline it fills, and the mask pixels on its side of the line between the two
  centres as seen by the camera.

The note says so. Nothing changes when the counts agree, or without a rig that maps the base frame
into the image.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable

import numpy as np

from plantorv.knowledge.track import NEAR_M, base_xy, class_of, next_object_id
from plantorv.logs import get_logger
from plantorv.model.mask import RLEMask
from plantorv.model.scene import Scene, SceneObject
from plantorv.model.symbolic import Atom, ObjectSymbol, SymbolicState

log = get_logger("knowledge")

# Two masks join across a gap the front block hides from the camera: at most about its height at the
# 35-60 degree views of a tabletop camera.
MAX_GAP_M = 0.04
TOL_M = 0.012  # footprint and height noise of one block's measurement


def resolve_trays(before_scene: Scene, before: SymbolicState, after: Scene, after_state: SymbolicState,
                  final_atoms: Iterable[Atom]) -> tuple[Scene, list[str]]:
    """``after`` with each mask that holds two of the blocks the robot left in a tray cut in two."""
    rig = after.rig
    if rig is None or rig.T_base_camera is None:
        return after, []
    objs_b = {o.symbol: o for o in before.objects}
    scene_b = {o.id: o for o in before_scene.objects}
    in_after = {(a.args[0], a.args[1]) for a in after_state.atoms if a.predicate == "in"}
    count_b = Counter(class_of(o) for o in before.objects)
    count_a = Counter(class_of(o) for o in after_state.objects)
    left: dict[tuple[str, tuple[str, str, str]], list[ObjectSymbol]] = {}
    for a in final_atoms:
        if a.predicate == "in" and a.args[0] in objs_b and a.args[1] in objs_b:
            p = objs_b[a.args[0]]
            left.setdefault((a.args[1], class_of(p)), []).append(p)
    objects = list(after.objects)
    notes: list[str] = []
    for (tray, k), known in sorted(left.items(), key=lambda kv: kv[0]):
        t_after = _counterpart(objs_b[tray], after_state)
        if t_after is None or count_a[k] >= count_b[k]:
            continue
        seen = [o for o in after_state.objects if class_of(o) == k and (o.symbol, t_after.symbol) in in_after]
        shapes = [scene_b[p.scene_id] for p in sorted(known, key=lambda p: p.symbol) if p.scene_id in scene_b]
        n_seen = len(seen)
        for o in seen:
            if n_seen >= len(known) or len(shapes) < 2:
                break
            parts = _two(next(x for x in objects if x.id == o.scene_id), shapes[0], shapes[1], after)
            if parts is None:
                continue
            objects = [x for x in objects if x.id != o.scene_id] + [parts[0]]
            objects.append(parts[1].model_copy(update={"id": next_object_id(objects)}))
            n_seen += 1
            count_a[k] += 1
            notes.append(f"{o.scene_id} ({o.tag or o.type}) in {tray} is as long as two of the {k[0] or k[1]}s the robot "
                         f"left there, end to end: counted as two")
    for n in notes:
        log.info("tray re-read: %s", n)
    return (after.model_copy(update={"objects": tuple(objects)}), notes) if notes else (after, [])


def _counterpart(tray: ObjectSymbol, after_state: SymbolicState) -> ObjectSymbol | None:
    """The tray in the photo after: the one of its class where it stood (trays do not move)."""
    xy = base_xy(tray)
    if xy is None:
        return None
    cands = [(math.dist(xy, q), o) for o in after_state.objects
             if class_of(o) == class_of(tray) and (q := base_xy(o)) is not None]
    best = min(cands, key=lambda c: c[0], default=None)
    return best[1] if best is not None and best[0] <= NEAR_M else None


def _sides(o: SceneObject) -> tuple[float, float] | None:
    if o.footprint_m is not None:
        return max(o.footprint_m), min(o.footprint_m)
    return None if o.size_m is None else (max(o.size_m[:2]), min(o.size_m[:2]))


def _two(o: SceneObject, a: SceneObject, b: SceneObject, scene: Scene) -> tuple[SceneObject, SceneObject] | None:
    """``o`` cut into blocks shaped like ``a`` and ``b`` lying end to end along its long side, if it is that."""
    so, sa, sb = _sides(o), _sides(a), _sides(b)
    if so is None or sa is None or sb is None or o.size_m is None or a.size_m is None or b.size_m is None \
            or o.position_base_m is None or o.mask is None or o.footprint_yaw_rad is None:
        return None
    (length, width), h = so, o.size_m[2]
    da, db = math.hypot(*sa), math.hypot(*sb)
    if not (max(da, db) + TOL_M < length <= da + db + MAX_GAP_M and length >= sa[1] + sb[1] - TOL_M
            and width <= max(da, db) + TOL_M and abs(h - max(a.size_m[2], b.size_m[2])) <= TOL_M):
        return None
    u = np.array([math.cos(o.footprint_yaw_rad), math.sin(o.footprint_yaw_rad)])
    c = np.asarray(o.position_base_m[:2], dtype=float)
    bottom = o.position_base_m[2] - h / 2.0
    ends, tops = [], []  # each part's box centre and top-face centre
    for (long_s, short_s), part_h, sign in ((sa, a.size_m[2], -1.0), (sb, b.size_m[2], 1.0)):
        along = (long_s + short_s) / 2.0  # its extent along the cut: between its sides, whichever way it is turned
        xy = c + sign * u * max(length / 2.0 - along / 2.0, 0.0)
        ends.append((float(xy[0]), float(xy[1]), bottom + part_h / 2.0))
        tops.append((float(xy[0]), float(xy[1]), bottom + part_h))
    assert scene.rig is not None and scene.rig.T_base_camera is not None
    T_camera_base = scene.rig.T_base_camera.inverse()  # noqa: N806 - frame naming
    cam = scene.rig.color
    if (cam.width, cam.height) != (scene.image_size.width, scene.image_size.height):
        cam = cam.scaled(scene.image_size.width, scene.image_size.height)
    centres_cam = T_camera_base.apply(np.array(ends))
    px = cam.project(T_camera_base.apply(np.array(tops)))
    if not np.all(np.isfinite(px)):
        return None
    mask = o.mask.decode()
    vv, uu = np.nonzero(mask)
    mid, v = (px[0] + px[1]) / 2.0, px[1] - px[0]
    second = (uu - mid[0]) * v[0] + (vv - mid[1]) * v[1] > 0
    out = []
    for i, (shape, side) in enumerate(((a, ~second), (b, second))):
        if not np.any(side):
            return None
        m = np.zeros_like(mask)
        m[vv[side], uu[side]] = True
        x0, y0, x1, y1 = int(uu[side].min()), int(vv[side].min()), int(uu[side].max()), int(vv[side].max())
        out.append(o.model_copy(update={
            "mask": RLEMask.encode(m), "bbox": (x0, y0, x1 - x0 + 1, y1 - y0 + 1),
            "centroid_px": (float(uu[side].mean()), float(vv[side].mean())),
            "grasp_px": (float(px[i][0]), float(px[i][1])),
            "position_base_m": ends[i], "position_camera_m": tuple(float(q) for q in centres_cam[i]),
            "size_m": shape.size_m, "footprint_m": shape.footprint_m,
        }))
    return out[0], out[1]
