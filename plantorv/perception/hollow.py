"""Trays by their shape: a mask whose top is a rim around a lower floor is a tray, whoever segmented it.

The ``geometric`` segmenter recognises a tray by the floor its rim encloses in the image; when blocks fill
the tray (the end state of every sorting task) little floor is left to enclose, and other segmenters
(``sam-onnx``, ``concept-http``) give no shape hint at all. This step looks at the mask in the table
plane instead. Inside its footprint rectangle, away from the walls, a box shows its own top face; a tray
shows its floor (low) and what stands on it (other masks), and of its own points only the floor:

* ``cover``: the fraction of the inner cells (5 mm) holding points of this mask near its top height;
* ``floor``: the fraction holding any point of the frame far below that top.

A low, wide mask (top 1.5–7 cm, footprint at least 9 × 6 cm, its own points lining at least three sides of
the footprint rectangle: ``walls``) with ``floor`` over ``min_floor`` and
``cover`` under ``max_cover`` (or ``floor`` over ``sure_floor``, whatever the cover: blocks of the tray's
own colour level with its rim) is marked ``kind_hint="tray"``, which the annotator and the grounding
(grasp point on the floor, footprint from the rim) use. A box, even with a block on top, shows nothing
lower inside its outline, so it stays a box.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy import ndimage

from plantorv.logs import get_logger
from plantorv.perception.base import FrameContext, Segment
from plantorv.perception.plane import plane_basis

log = get_logger("perception")


@dataclass(frozen=True, slots=True)
class HollowConfig:
    min_top_m: float = 0.015
    max_top_m: float = 0.07  # a tray is shallow (sim trays 3.5-4.5 cm); a lying can, a box is not
    min_long_m: float = 0.09  # the largest block is 6 cm; the smallest tray 14 cm
    min_short_m: float = 0.06
    inset_m: float = 0.015  # walls plus mixed pixels: the inner rectangle starts this far in
    cell_m: float = 0.005
    max_cover: float = 0.6  # a same-colour block at rim height fills ~0.4; solid boxes measure ~1
    min_floor: float = 0.08
    # Floor seen over this much of the inside is a tray whatever the cover (two blocks of its colour
    # level with the rim); solid boxes and cylinders show at most 0.02 (mixed pixels at their edges).
    sure_floor: float = 0.15
    wall_share: float = 0.6
    # Measured: every visible sim tray lines all four sides, three when blocks as tall as its rim hide a
    # wall; real cans, drills and bowls line 0-3, and what they show "inside" is not level.
    min_walls: int = 3
    level_m: float = 0.006


@dataclass(frozen=True, slots=True)
class Hollowness:
    top_m: float
    long_m: float
    short_m: float
    cover: float
    floor: float
    walls: int = 4  # sides of the footprint rectangle the mask's own points line (a tray has all four)


Window = tuple[slice, slice]


def window(box: Window, shape: tuple[int, ...]) -> Window:
    """The mask's image box grown by a tenth of its size (at least 4 px): it holds every pixel whose point
    lies inside the object's footprint (a tray's floor is seen through the rim's opening, within the rim's
    own image outline)."""
    ys, xs = box
    my = max(4, (ys.stop - 1 - ys.start) // 10)
    mx = max(4, (xs.stop - 1 - xs.start) // 10)
    return (slice(max(0, ys.start - my), min(shape[0], ys.stop + my)),
            slice(max(0, xs.start - mx), min(shape[1], xs.stop + mx)))


def measure_hollow(ab: np.ndarray, h: np.ndarray, valid: np.ndarray, mask: np.ndarray,
                   cfg: HollowConfig) -> Hollowness | None:
    """``ab`` (H, W, 2) table-plane coordinates of every pixel, ``h`` its height, ``valid`` where both
    are known; ``mask`` the object. None when the mask has too few points to say."""
    box = ndimage.find_objects(mask.astype(np.uint8))
    if not box or box[0] is None:
        return None
    win = window(box[0], mask.shape)
    return measure_window(ab[win], h[win], valid[win], mask[win], cfg)


def measure_window(ab: np.ndarray, h: np.ndarray, valid: np.ndarray, mask: np.ndarray,
                   cfg: HollowConfig) -> Hollowness | None:
    """:func:`measure_hollow` on arrays already cut to the mask's :func:`window`."""
    own = mask & valid
    hv = h[own]
    if hv.size < 30:
        return None
    rough = float(np.percentile(hv, 95.0))
    top = float(np.median(hv[hv >= rough - 0.005]))
    if not cfg.min_top_m <= top <= cfg.max_top_m:
        return Hollowness(top, 0.0, 0.0, 1.0, 0.0)
    body = ab[own][hv > 0.3 * top].astype(np.float32)
    if body.shape[0] < 30:
        return None
    (cx, cy), (rw, rh), ang = cv2.minAreaRect(body * 1000.0)
    cx, cy, rw, rh = cx / 1000.0, cy / 1000.0, rw / 1000.0, rh / 1000.0
    long_m, short_m = max(rw, rh), min(rw, rh)
    if long_m < cfg.min_long_m or short_m < cfg.min_short_m:
        return Hollowness(top, long_m, short_m, 1.0, 0.0)
    t = np.radians(ang)
    ax = np.array([np.cos(t), np.sin(t)], np.float32)
    ay = np.array([-np.sin(t), np.cos(t)], np.float32)
    hx, hy = rw / 2.0 - cfg.inset_m, rh / 2.0 - cfg.inset_m
    sab = ab.reshape(-1, 2)
    sh = h.reshape(-1)
    sv = valid.reshape(-1)
    sm = mask.reshape(-1)
    d = sab - np.array([cx, cy], np.float32)
    u, v = d @ ax, d @ ay
    inside = sv & (np.abs(u) < hx) & (np.abs(v) < hy)
    if not inside.any():
        return Hollowness(top, long_m, short_m, 0.0, 0.0)
    nx, ny = max(1, int(2 * hx / cfg.cell_m)), max(1, int(2 * hy / cfg.cell_m))
    ix = np.clip(((u[inside] + hx) / cfg.cell_m).astype(np.int64), 0, nx - 1)
    iy = np.clip(((v[inside] + hy) / cfg.cell_m).astype(np.int64), 0, ny - 1)
    cell = iy * nx + ix
    seen = np.bincount(cell, minlength=nx * ny) > 0
    near_top = sm[inside] & (sh[inside] >= top - max(0.008, 0.25 * top))
    low = (sh[inside] < 0.4 * top) & _level(h, valid, cfg).reshape(-1)[inside]
    n_seen = max(int(seen.sum()), 1)
    cover = int((np.bincount(cell[near_top], minlength=nx * ny) > 0).sum()) / n_seen
    floor = int((np.bincount(cell[low], minlength=nx * ny) > 0).sum()) / n_seen
    own_s = sv & sm
    walls = _walls(u[own_s], v[own_s], rw / 2.0, rh / 2.0, cfg)
    return Hollowness(top, long_m, short_m, cover, floor, walls)


def _level(h: np.ndarray, valid: np.ndarray, cfg: HollowConfig) -> np.ndarray:
    """Pixels whose 5 × 5 neighbourhood spans less than ``level_m`` of height: a floor, not the side of a
    lying can or the table seen through the notch of an L-shaped object at a slant."""
    hi = cv2.dilate(np.where(valid, h, -1.0).astype(np.float32), np.ones((5, 5), np.uint8))
    lo = cv2.erode(np.where(valid, h, 1.0).astype(np.float32), np.ones((5, 5), np.uint8))
    return np.asarray(valid & (hi - lo < cfg.level_m))


def _walls(u: np.ndarray, v: np.ndarray, half_u: float, half_v: float, cfg: HollowConfig) -> int:
    """How many sides of the footprint rectangle (half sizes ``half_u``, ``half_v``) the mask's points
    line along at least ``wall_share`` of their length: a tray's rim runs round its floor, the notch of
    an L-shaped object or the table seen past a lying can is open on one or two sides."""
    n = 0
    for along, across, half_along, half_across in ((v, u, half_v, half_u), (v, -u, half_v, half_u),
                                                   (u, v, half_u, half_v), (u, -v, half_u, half_v)):
        band = across > half_across - cfg.inset_m
        cells = max(1, int(2 * half_along / cfg.cell_m))
        idx = np.clip(((along[band] + half_along) / cfg.cell_m).astype(np.int64), 0, cells - 1)
        n += int(np.unique(idx).size >= cfg.wall_share * cells)
    return n


def is_hollow(m: Hollowness | None, cfg: HollowConfig) -> bool:
    return (m is not None and m.long_m >= cfg.min_long_m and m.short_m >= cfg.min_short_m and m.walls >= cfg.min_walls
            and m.floor > cfg.min_floor and (m.cover < cfg.max_cover or m.floor >= cfg.sure_floor))


def mark_hollow(ctx: FrameContext, segments: list[Segment], h: np.ndarray,
                cfg: HollowConfig | None = None) -> list[Segment]:
    """``segments`` with ``kind_hint="tray"`` on every unhinted mask that is shaped like a tray."""
    cfg = cfg or HollowConfig()
    todo = [i for i, s in enumerate(segments) if s.kind_hint is None]
    if not todo or ctx.support_plane is None:
        return segments
    basis = plane_basis(ctx.support_plane).astype(np.float32)
    out = list(segments)
    for i in todo:
        mask = np.asarray(segments[i].mask, dtype=bool)
        box = ndimage.find_objects(mask.astype(np.uint8))
        if not box or box[0] is None:
            continue
        # Only the mask's window goes to the table plane: the rest of the image says nothing about it.
        win = window(box[0], mask.shape)
        ab = ctx.points_camera[win].astype(np.float32) @ basis[:2].T
        valid = np.isfinite(h[win]) & np.isfinite(ab).all(axis=-1)
        m = measure_window(ab, h[win], valid, mask[win], cfg)
        if is_hollow(m, cfg):
            assert m is not None
            log.info("mask %d is hollow (rim %.0f mm, %.0f x %.0f mm, cover %.2f, floor %.2f): a tray", i,
                     m.top_m * 1000, m.long_m * 1000, m.short_m * 1000, m.cover, m.floor)
            out[i] = replace(segments[i], kind_hint="tray")
    return out
