"""``geometric``: the embedded segmenter — support plane, height above it, depth and colour edges.

1. Heights above the support plane (fitted by RANSAC unless the context already carries one).
2. Pixels more than ``min_height_m`` above the plane are object candidates.
3. Boundaries cut them apart: **depth discontinuities** (a jump larger than a few pixel footprints),
   **chromaticity edges** in linear RGB (shading multiplies linear RGB, so r/(r+g+b) and g/(r+g+b) are
   shading-invariant: faces of one block do not split, touching blocks of different colour do), very
   strong intensity edges (white next to black), and pixels without depth.
4. Connected components of what remains (4-connectivity), small ones dropped, then every cut pixel
   joins the nearest component of the same connected candidate piece (a labelled distance transform).
5. **Trays**: a tray's floor lies within a few mm of the table, inside the naive plane band, so it is not
   a candidate; but its rim is, and the rim encloses the floor in the image. Every region enclosed by
   candidates is examined: if one component surrounds it and the region is large compared with that
   component and low compared with its top, the component is a tray and the region is its floor
   (objects standing in it are separate components already, so they are not part of the floor).
   Small enclosed regions become part of the enclosing object (hole filling).
6. Pixels without depth count as candidates when their colour is not the table's and they lie in the
   depth camera's field of view (dark surfaces without sensor return, flying-pixel gaps on thin rims);
   touching same-colour pieces whose shared boundary is depth-continuous are merged back (cuts that
   were not object boundaries). A cut pixel whose nearest label lies across background grows a label
   from inside its own piece instead (a tray wall without depth next to a block on the floor).
7. Rim pieces an occluder cut off (a bottle in front of a tray's back wall) rejoin their tray; pieces
   whose top is a filled patch (a block in a tray of its own colour) never count as rim
   (:mod:`geometric_trays`). Depth-jump thresholds are metric (fraction of depth), the area thresholds
   fractions of the image, so the same scene segments alike at any resolution.
8. A block in a tray of its own colour that still ended up in the tray's label (depth-continuous with the
   wall behind it) is cut out by height: in the table plane, a tray's points well above its floor that
   form a patch much wider than a wall are an object standing on the floor (:mod:`geometric_instray`).
   Trays the enclosure test of step 5 missed (a floor the blocks fill) are recognised by their shape
   first (:mod:`plantorv.perception.hollow`).
9. A stack of one colour is cut where its upward-facing points show a second top face a block's height
   below the first (:mod:`geometric_stacks`).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from plantorv.logs import get_logger
from plantorv.model.scene import Plane
from plantorv.perception.base import BackendOptions, FrameContext, Segment
from plantorv.perception.filters import FilterConfig
from plantorv.perception.hollow import HollowConfig, is_hollow, measure_window, window
from plantorv.perception.plane import fit_support_plane, heights, plane_basis
from plantorv.perception.refine import outlines, refine_masks
from plantorv.perception.thin import thin_objects
from plantorv.perception.segmenters.geometric_chroma import chroma_distance as _chroma_distance
from plantorv.perception.segmenters.geometric_chroma import chromaticity as _chromaticity
from plantorv.perception.segmenters.geometric_chroma import piece_distance
from plantorv.perception.segmenters.geometric_instray import split_standing
from plantorv.perception.segmenters.geometric_stacks import split_stacks
from plantorv.perception.segmenters.geometric_texture import (
    absorb_specks,
    piece_stats,
    reconcile,
    segment_texture,
    split_necks,
    surface_segments,
    texture_share,
)
from plantorv.perception.surfaces import baseline_px, concave_creases, flying, surface
from plantorv.perception.surfaces import depth_edges as find_depth_edges
from plantorv.perception.segmenters.geometric_trays import absorb_rim_pieces, enclosed_regions

log = get_logger("perception")


@dataclass(frozen=True, slots=True)
class GeometricConfig:
    min_height_m: float = 0.012  # above the table noise band and a tray floor (5 mm + noise)
    table_chroma: float = 0.05  # colour distance from the table for a no-depth pixel to be a candidate
    depth_jump_m: float = 0.008  # plus `depth_jump_rel` × depth
    # 6 pixel footprints of a 1080p colour camera (fx ≈ 1120). Metric rather than in pixels of the image at
    # hand: at half resolution a pixel-based allowance doubles and two blocks 1.5 cm apart (a ~15 mm jump
    # where one hides the other's foot) would no longer be cut apart.
    depth_jump_rel: float = 6.0 / 1120.0
    depth_jump_sigmas: float = 4.0  # plus this many noise σ(z) of the sensor (from the table's residuals)
    chroma_edge: float = 0.035  # chromaticity change per pixel (Sobel, normalised)
    intensity_edge: float = 0.55  # |Δ log intensity| per pixel: only very strong steps (white/black)
    min_area_frac: float = 4e-5  # final masks smaller than this fraction of the image are noise
    fragment_frac: float = 1.5e-4  # pieces smaller than this (a 1080p block is ~1e-3) rejoin a neighbour
    # Chromaticity distance below which two pieces count as the same colour (depth-continuous touching
    # pieces merge; pieces around one floor form one tray): above the change a specular highlight makes
    # between a lit top and a side face (~0.07), below the closest palette pair (orange/brown ~0.11).
    same_color_chroma: float = 0.09
    # Linear intensity, relative to the table's, below which a pixel is a dark surface (black plastic:
    # ~0.01–0.03) rather than a shaded face of a coloured one.
    dark_intensity: float = 0.05
    tray_floor_ratio: float = 0.1  # enclosed area / rim area above which a component is a tray
    tray_min_top_m: float = 0.015
    # A piece next to a tray floor whose top face is a filled patch at least this wide stands in the tray
    # (a block); rim pieces have strip-shaped tops one wall thick.
    standing_min_side_m: float = 0.02
    standing_min_fill: float = 0.55
    tray_max_side_m: float = 0.22  # a rim piece may not grow a tray beyond this
    rim_margin_m: float = 0.015  # slack around a tray's footprint rectangle when collecting rim pieces
    # Share of a piece's interior on colour edges above which it is printed or textured (uniform sim
    # blocks and trays measure ≤ 0.065, real printed packaging 0.1–0.8): colour never cuts it off a neighbour.
    textured: float = 0.10
    # The area-weighted share over the pieces of a surface segment above which the segment is printed: a
    # stack of uniform blocks measures what its blocks do, printed packaging is mostly textured pieces.
    printed: float = 0.08
    surface_baseline_m: float = 0.008  # normals from points this far apart on the surface
    flying_angle_deg: float = 78.0  # a surface seen more edge-on than this is a smeared depth jump
    crease_angle_deg: float = 40.0
    min_object_area_m2: float = 4e-4  # an object shows at least 4 cm² of surface (a 3 cm block shows 9+)
    alone_area_m2: float = 1e-3  # ... and 10 cm² when it touches nothing (seen whole)
    neck_m: float = 0.012  # smeared depth joining two objects through a bridge narrower than this: cut
    neck_part_frac: float = 1.5e-3  # each side of such a cut holds at least this share of the image  # normals turning towards each other by more: a concave crease


class GeometricSegmenter:
    """Embedded default segmenter; no weights, no network."""

    name = "geometric"
    # Masks from geometry are already object-level; 1080p blocks are ~0.1 % of the image, so the paper's
    # 0.35 % lower bound would drop them (see filters.py).
    default_filters = FilterConfig(min_area_pct=0.01, max_area_pct=15.0, large_area_pct=None)

    def __init__(self, options: BackendOptions | None = None, config: GeometricConfig | None = None,
                 **_: object) -> None:
        self.options = options
        self.config = config or GeometricConfig()

    @classmethod
    def check_available(cls) -> str | None:
        return None

    def setup(self) -> None:
        pass

    def close(self) -> None:
        pass

    def segment(self, ctx: FrameContext) -> list[Segment]:
        cfg = self.config
        plane = ctx.support_plane or fit_support_plane(ctx.points_camera)
        h = heights(ctx.points_camera, plane)
        depth = ctx.depth_m
        valid = np.isfinite(depth)
        hh, ww = depth.shape
        chroma = _chromaticity(ctx.rgb)
        table = valid & (np.abs(h) < 0.004)
        ref = np.median(chroma[table], axis=0) if table.any() else np.median(chroma.reshape(-1, 3), axis=0)
        # Candidates: points above the table, and pixels without depth whose colour is not the table's
        # (dark surfaces without sensor return, flying-pixel gaps on thin rims).
        not_table = _chroma_distance(chroma, ref) > cfg.table_chroma
        over = ctx.over_table if ctx.over_table is not None else (
            ctx.table.over_table(ctx.points_camera) if ctx.table is not None else valid)
        cand = (valid & over & (h > cfg.min_height_m)) | (~valid & not_table & _depth_field_of_view(valid))

        sigma = ctx.table.sigma(np.nan_to_num(depth)) if ctx.table is not None else np.full_like(depth, 0.0015)
        depth_edges = find_depth_edges(depth, sigma, cfg.depth_jump_m, cfg.depth_jump_rel, cfg.depth_jump_sigmas)
        color_edges = _color_edges(chroma, cfg)
        breaks = _surface_edges(ctx, cand, cfg)
        edges = depth_edges | color_edges | breaks | ~valid
        core = (cand & ~edges).astype(np.uint8)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=4)
        min_area = max(4, int(cfg.min_area_frac * hh * ww))
        fragment = max(min_area, int(cfg.fragment_frac * hh * ww))
        keep = np.zeros(n, dtype=bool)
        keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= fragment
        labels = np.where(keep[labels], labels, 0).astype(np.int32)
        # Cut pixels and dropped fragments rejoin a neighbour; pixels without depth, and very dark ones,
        # only one of their colour (the black lower block of a stack, whose depth is patchy, must not be
        # swallowed by the block on top of it).
        dark = chroma[..., 2] < cfg.dark_intensity * float(ref[2])
        labels = _keep_dark_apart(labels, _assign_nearest(labels, cand & valid), dark)
        labels = _join_same_color(labels, _assign_nearest(labels, cand), chroma, cfg)
        labels = _label_orphans(labels, cand, valid & (h > cfg.min_height_m), fragment)
        labels = _merge_continuous(labels, depth, chroma, cfg, depth_edges | breaks)
        # Geometry first: the surface segments decide which colour pieces are one object.
        segments = surface_segments(cand & valid, cand & valid & ~(depth_edges | breaks), fragment)
        neck = baseline_px(ctx.frame.rig.color.fx, float(np.nanmedian(depth[cand])) if cand.any() else 1.0,
                           cfg.neck_m / 2, lo=1, hi=40)
        segments = split_necks(segments, neck, int(cfg.neck_part_frac * hh * ww))
        band = max(2, round(min(hh, ww) / 240))
        tex = texture_share(labels, color_edges, band)
        stats = piece_stats(labels, tex <= cfg.textured, chroma, h, _up_facing(ctx, plane, cand))
        # Printed: colour edges all over the segment, and most of them inside its pieces rather than on the
        # lines between them (two small blocks, one in front of the other, have a long line and no print).
        printed = (texture_share(segments, color_edges, band) > cfg.printed) & (
            segment_texture(labels, segments, tex, stats.area) > 0.5 * cfg.printed)
        labels = reconcile(labels, segments, stats, printed, depth,
                           same_color=cfg.same_color_chroma, step_px=band)
        import os
        if os.environ.get("GEOONLY"):
            labels = np.where(segments > 0, segments, np.where(labels > 0, labels + int(segments.max()), 0)).astype(np.int32)

        kinds: dict[int, str] = {}
        basis = plane_basis(plane).astype(np.float32)
        ab = ctx.points_camera @ basis[:2].T  # (H, W, 2) coordinates in the table plane
        labels = enclosed_regions(labels, h, chroma, cfg, kinds, ab)
        _hollow_kinds(labels, h, ab, kinds)
        labels = absorb_rim_pieces(labels, h, chroma, cfg, kinds, ab)
        labels = split_standing(labels, h, cfg, kinds, ab, depth_edges)
        labels = split_stacks(labels, h, ctx.points_camera, plane, kinds, fragment)
        labels = absorb_specks(labels, depth, ctx.frame.rig.color.fx, cfg.min_object_area_m2, cfg.alone_area_m2)

        on_table = valid & over & (np.abs(h) < np.maximum(3.0 * sigma, 0.003))
        ids = [int(k) for k in np.unique(labels) if k > 0 and int((labels == k).sum()) >= min_area]
        masks = [labels == k for k in ids]
        hulls = outlines(masks, ctx.points_camera, h, np.asarray(plane.normal), ctx.frame.rig.color)
        for m in _thin(labels, hulls, chroma, h, on_table, valid & over, sigma, depth, ctx.frame.rig.color.fx,
                       cfg.same_color_chroma):
            # A thin object on its own: its outline is its own patch.
            ids.append(int(labels.max()) + len(ids) + 1)
            masks.append(m)
            hulls.append(m)
        masks = refine_masks(masks, ctx.rgb, on_table, feat=chroma, hulls=hulls)
        segs = [Segment(mask=m, score=1.0, kind_hint=kinds.get(k)) for k, m in zip(ids, masks, strict=True)
                if int(m.sum()) >= min_area]
        log.info("geometric: %d segments (%d trays)", len(segs), sum(s.kind_hint == "tray" for s in segs))
        return segs


def _thin(labels: np.ndarray, hulls: list[np.ndarray], feat: np.ndarray, h: np.ndarray, on_table: np.ndarray,
          over: np.ndarray, sigma: np.ndarray, depth: np.ndarray, fx: float, same_color: float) -> list[np.ndarray]:
    """Thin objects lying on the table (:mod:`plantorv.perception.thin`) that are objects of their own.
    Colour inside an object's outline (``hulls``: a bowl's floor, the lower part of its wall) belongs to
    that object; a patch touching an object, or of its colour close by, is part of it (refining its
    outline adds it), and a patch of another colour right beside an object is its shadow or smeared edge."""
    free = over.copy()
    for hl in hulls:
        free &= ~hl
    found = thin_objects(feat, h, on_table, free, sigma, depth, fx)
    ww = labels.shape[1]
    disks = [cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * max(lo, round(ww / f)) + 1,) * 2)
             for lo, f in ((3, 80), (6, 20))]
    out: list[np.ndarray] = []
    for m in found:
        mu = m.astype(np.uint8)
        near, close = ([int(k) for k in np.unique(labels[(cv2.dilate(mu, d) > 0) & ~m]) if k > 0] for d in disks)
        colour = np.median(feat[m], axis=0)
        alike = [k for k in close if piece_distance(colour, np.median(feat[labels == k], axis=0)) < same_color]
        if not near and not alike:
            out.append(m)
    return out


def _hollow_kinds(labels: np.ndarray, h: np.ndarray, ab: np.ndarray, kinds: dict[int, str]) -> None:
    """Trays the enclosure test missed (blocks fill the floor, or one of the tray's own colour stands
    level with the rim) by their shape (:mod:`plantorv.perception.hollow`), so that the steps after it
    treat them as trays: rim pieces rejoin them, blocks standing in them are cut out."""
    cfg = HollowConfig()
    valid = np.isfinite(h) & np.isfinite(ab).all(axis=-1)
    for k, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None or kinds.get(k) == "tray":
            continue
        win = window(sl, labels.shape)
        if is_hollow(measure_window(ab[win], h[win], valid[win], labels[win] == k, cfg), cfg):
            kinds[k] = "tray"


def _up_facing(ctx: FrameContext, plane: Plane, cand: np.ndarray) -> np.ndarray:
    """(H, W) bool: the surface faces up (within 30° of the table's normal)."""
    srf = ctx.surface
    if srf is None:
        z = ctx.depth_m[cand & np.isfinite(ctx.depth_m)]
        srf = surface(ctx.points_camera, ctx.frame.rig.color.fx, float(np.median(z)) if z.size else float("nan"))
    with np.errstate(invalid="ignore"):
        up = srf.normals @ np.asarray(plane.normal, np.float32) > np.float32(0.866)
    return srf.full(up, ctx.shape)


def _surface_edges(ctx: FrameContext, cand: np.ndarray, cfg: GeometricConfig) -> np.ndarray:
    """Flying pixels (a depth jump the sensor smeared over several pixels) and concave creases (one object
    standing on another), from normals at a baseline of ``surface_baseline_m``."""
    srf = ctx.surface
    if srf is None:
        z = ctx.depth_m[cand & np.isfinite(ctx.depth_m)]
        srf = surface(ctx.points_camera, ctx.frame.rig.color.fx, float(np.median(z)) if z.size else float("nan"),
                      cfg.surface_baseline_m)
    edges = flying(srf.points, srf.normals, cfg.flying_angle_deg) | concave_creases(
        srf.points, srf.normals, srf.r, cfg.crease_angle_deg)
    return srf.full(edges, ctx.shape)


def _color_edges(feat: np.ndarray, cfg: GeometricConfig) -> np.ndarray:
    s = feat[..., 2]
    chroma = feat[..., :2]
    g = np.zeros(feat.shape[:2], dtype=np.float32)
    for c in range(2):
        gx = np.asarray(cv2.Sobel(chroma[..., c], cv2.CV_32F, 1, 0, ksize=3), dtype=np.float32) / 8.0
        gy = np.asarray(cv2.Sobel(chroma[..., c], cv2.CV_32F, 0, 1, ksize=3), dtype=np.float32) / 8.0
        g += gx * gx + gy * gy
    # Chromaticity is noise for very dark pixels; weight it by how much light there is.
    weight = np.clip(s / 0.15, 0.0, 1.0)
    edges = np.sqrt(g) * weight > cfg.chroma_edge
    logi = np.log(s)
    gx = cv2.Sobel(logi, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gy = cv2.Sobel(logi, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return np.asarray(edges | (np.sqrt(gx * gx + gy * gy) > cfg.intensity_edge))


def _assign_nearest(labels: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Every unlabelled ``allowed`` pixel takes the label of the nearest labelled pixel of the same
    connected piece of ``allowed`` (so a cut never jumps across background)."""
    todo = allowed & (labels == 0)
    if not todo.any() or not (labels > 0).any():
        return labels
    _, pieces = cv2.connectedComponents(allowed.astype(np.uint8), connectivity=8)
    _, nearest = cv2.distanceTransformWithLabels(
        (labels == 0).astype(np.uint8), cv2.DIST_L2, 3, labelType=cv2.DIST_LABEL_PIXEL
    )
    seeds = labels > 0
    lut_label = np.zeros(int(nearest.max()) + 1, dtype=np.int32)
    lut_piece = np.zeros_like(lut_label)
    lut_label[nearest[seeds]] = labels[seeds]
    lut_piece[nearest[seeds]] = pieces[seeds]
    idx = nearest[todo]
    same = lut_piece[idx] == pieces[todo]
    out = labels.copy()
    ys, xs = np.nonzero(todo)
    out[ys[same], xs[same]] = lut_label[idx[same]]
    if not same.all():
        # The nearest labelled pixel lies in another piece (a tray wall without depth whose closest label
        # is the block standing on the floor next to it): grow labels inside the piece instead.
        out = _grow_within(out, todo & (out == 0), allowed)
    return out


def _grow_within(labels: np.ndarray, todo: np.ndarray, allowed: np.ndarray, max_steps: int = 400) -> np.ndarray:
    """Geodesic label growth: ``todo`` pixels take a neighbour's label one pixel per step, moving only
    through ``allowed`` pixels (a label never jumps across background)."""
    ys, xs = np.nonzero(todo)
    hh, ww = labels.shape
    pad = 2
    y0, y1 = max(0, int(ys.min()) - pad), min(hh, int(ys.max()) + pad + 1)
    x0, x1 = max(0, int(xs.min()) - pad), min(ww, int(xs.max()) + pad + 1)
    lab = labels[y0:y1, x0:x1].astype(np.float32)  # exact for labels below 2**24
    free = todo[y0:y1, x0:x1] & allowed[y0:y1, x0:x1]
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    for _ in range(max_steps):
        grown = cv2.dilate(lab, cross)
        new = free & (lab == 0) & (grown > 0)
        if not new.any():
            break
        lab[new] = grown[new]
    out = labels.copy()
    out[y0:y1, x0:x1] = lab.astype(np.int32)
    return out


def _merge_continuous(labels: np.ndarray, depth: np.ndarray, feat: np.ndarray, cfg: GeometricConfig,
                      discontinuous: np.ndarray | None = None) -> np.ndarray:
    """Undo cuts that were not object boundaries: two touching pieces of the same colour whose shared
    boundary is mostly depth-continuous are one object (a tray rim cut where its thin walls meet depth
    edges). Touching same-colour objects were never cut apart by anything but a depth jump, so this
    cannot merge what the edges separated for a reason."""
    z = np.where(np.isfinite(depth), depth, np.nan)
    keys: list[np.ndarray] = []
    cont: list[np.ndarray] = []
    if discontinuous is not None:  # a jump smeared over a few pixels, a crease: not continuous either
        z = np.where(cv2.dilate(discontinuous.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0, np.float32(1e3), z)
    for a, b, za, zb in ((labels[:, :-1], labels[:, 1:], z[:, :-1], z[:, 1:]),
                         (labels[:-1], labels[1:], z[:-1], z[1:])):
        sel = (a != b) & (a > 0) & (b > 0)
        if not sel.any():
            continue
        lo, hi = np.minimum(a[sel], b[sel]).astype(np.int64), np.maximum(a[sel], b[sel]).astype(np.int64)
        dz = np.abs(za[sel] - zb[sel])
        known = np.isfinite(dz)  # pairs without depth on one side say nothing either way
        thr = cfg.depth_jump_m + cfg.depth_jump_rel * np.nan_to_num(za[sel], nan=0.0)
        keys.append(lo * (int(labels.max()) + 1) + hi)
        cont.append(np.where(known, (dz < thr).astype(np.int8), np.int8(-1)))
    if not keys:
        return labels
    k = np.concatenate(keys)
    c = np.concatenate(cont)
    uniq, inv = np.unique(k, return_inverse=True)
    total = np.bincount(inv, weights=(c >= 0).astype(float))
    good = np.bincount(inv, weights=(c == 1).astype(float))
    base = int(labels.max()) + 1
    parent = np.arange(base)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = int(parent[x])
        return x

    slices = ndimage.find_objects(labels)
    color: dict[int, np.ndarray] = {}

    def col(i: int) -> np.ndarray:
        if i not in color:
            sl = slices[i - 1]
            color[i] = np.median(feat[sl][labels[sl] == i], axis=0)
        return color[i]

    for key, n_all, n_good in zip(uniq, total, good, strict=True):
        # A boundary without depth on it says nothing: same-colour objects touching across a depth jump
        # lose exactly those pixels to the sensor's flying-pixel filter, so it never merges.
        if n_all < 3 or n_good < 0.5 * n_all:
            continue
        i, j = int(key // base), int(key % base)
        if float(_chroma_distance(col(i), col(j))) < cfg.same_color_chroma:
            ri, rj = find(i), find(j)
            if ri != rj:
                parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([find(i) for i in range(base)])
    return roots[labels].astype(np.int32)


def _join_same_color(labels: np.ndarray, proposed: np.ndarray, feat: np.ndarray, cfg: GeometricConfig
                     ) -> np.ndarray:
    """Accept the labels ``proposed`` for unlabelled pixels only where the pixel has the label's colour."""
    new = (proposed > 0) & (labels == 0)
    if not new.any():
        return labels
    ids = np.unique(proposed[new])
    ref = np.zeros((int(proposed.max()) + 1, 3), np.float32)
    slices = ndimage.find_objects(labels, max_label=int(proposed.max()))
    for k in ids:
        sl = slices[k - 1]
        if sl is not None:
            ref[k] = np.median(feat[sl][labels[sl] == k], axis=0)
    ok = new.copy()
    ok[new] = _chroma_distance(feat[new], ref[proposed[new]]) < cfg.same_color_chroma
    out = labels.copy()
    out[ok] = proposed[ok]
    return out


def _keep_dark_apart(labels: np.ndarray, proposed: np.ndarray, dark: np.ndarray) -> np.ndarray:
    """``proposed`` (labels grown over unlabelled pixels), except that a dark pixel does not join a label
    that is not dark itself: those pixels stay free to form the dark object they belong to."""
    new = (proposed != labels) & (proposed > 0)
    if not (new & dark).any():
        return proposed
    n = int(proposed.max()) + 1
    seeds = labels > 0
    dark_share = np.bincount(labels[seeds], weights=dark[seeds].astype(np.float64), minlength=n)
    size = np.bincount(labels[seeds], minlength=n)
    dark_label = dark_share > 0.5 * np.maximum(size, 1)
    out = proposed.copy()
    out[new & dark & ~dark_label[proposed]] = 0
    return out


def _depth_field_of_view(valid: np.ndarray) -> np.ndarray:
    """The part of the colour image the depth camera covers: the convex hull of the pixels with depth.
    Outside it a missing depth says nothing about the surface."""
    ys, xs = np.nonzero(valid[::4, ::4])
    fov = np.zeros(valid.shape, np.uint8)
    if xs.size >= 3:
        hull = cv2.convexHull(np.stack([xs * 4, ys * 4], axis=1).astype(np.int32))
        cv2.fillConvexPoly(fov, hull, 1)
    return fov.astype(bool)


def _label_orphans(labels: np.ndarray, cand: np.ndarray, high: np.ndarray, min_area: int) -> np.ndarray:
    """Candidate pieces that received no label at all (e.g. a black object whose depth is mostly
    missing, so every core fragment was too small) become objects of their own — if some of their
    pixels do have depth above the table (a dark background region without depth has none)."""
    orphan = (cand & (labels == 0)).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(orphan, connectivity=8)
    raised = np.bincount(lab[high & (orphan > 0)], minlength=n)
    area = stats[:, cv2.CC_STAT_AREA]
    ok = (area >= min_area) & (raised >= np.maximum(3, 0.02 * area))
    big = np.flatnonzero(ok[1:]) + 1
    if big.size == 0:
        return labels
    out = labels.copy()
    lut = np.zeros(n, dtype=np.int32)
    lut[big] = int(labels.max()) + 1 + np.arange(big.size)
    sel = lut[lab] > 0
    out[sel] = lut[lab][sel]
    return out
