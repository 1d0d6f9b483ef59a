"""``geometric``: the embedded segmenter — geometry first, colour as a weak cue, trays and stacks by shape.

1. **Candidates** (:mod:`plantorv.perception.table`): points more than ``min_height_m`` above the table
   and over its extent, plus pixels without depth whose colour is not the table's inside the depth
   camera's view (dark surfaces without sensor return, flying-pixel gaps on thin rims).
2. **Edges**: depth jumps beyond ``depth_jump_m + depth_jump_rel·z + depth_jump_sigmas·σ(z)`` (σ the
   sensor's noise measured on the table), surface edges from the normals
   (:mod:`plantorv.perception.surfaces`: flying pixels where a jump is smeared, concave creases where
   one object stands on another), and colour edges.
3. **Colour pieces** (:mod:`geometric_pieces`): the candidates cut by all edges; **surface segments**
   (:mod:`geometric_surface`): cut by depth and surface edges only.
4. **Reconciled** (:mod:`geometric_reconcile`): the colour pieces of one surface segment are one object
   unless uniform pieces of different colours are stacked, a depth step apart or joined only through a
   bottleneck — print and texture never split an object, two uniform blocks stacked stay two.
5. **Trays** (:mod:`geometric_trays`, :mod:`plantorv.perception.hollow`): a rim enclosing a low floor, or
   a shallow mask whose rim lines its footprint round a level floor, is a tray; rim pieces an occluder
   cut off rejoin it, objects standing on its floor are cut out (:mod:`geometric_instray`).
6. **Stacks of one colour** are cut where a second top face shows a block's height below the first, or
   where the outline steps out under a wider upper block (:mod:`geometric_stacks`); **specks** too small to be objects join a neighbour or vanish.
7. **Thin objects** lying on the table are found by colour contrast (:mod:`plantorv.perception.thin`).
8. **Outlines** from colour (:mod:`plantorv.perception.refine`): each mask's hull, reaching down to where
   it meets the table, is filled with what looks like the object and trimmed of what looks like the
   table (a bowl's floor, a lid without depth, depth smeared past an edge).

Depth-jump thresholds are metric, area thresholds fractions of the image or metric surfaces, so the same
scene segments alike at any resolution.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from plantorv.backend import Backend
from plantorv.logs import get_logger
from plantorv.model.scene import Plane
from plantorv.perception.base import BackendOptions, FrameContext, Segment
from plantorv.perception.filters import FilterConfig
from plantorv.perception.hollow import HollowConfig, is_hollow, measure_window, window
from plantorv.perception.plane import fit_support_plane, heights, plane_basis
from plantorv.perception.refine import outlines, refine_masks
from plantorv.perception.segmenters.geometric_chroma import chroma_distance as _chroma_distance
from plantorv.perception.segmenters.geometric_chroma import chromaticity as _chromaticity
from plantorv.perception.segmenters.geometric_config import GeometricConfig
from plantorv.perception.segmenters.geometric_instray import split_standing
from plantorv.perception.segmenters.geometric_pieces import color_edges as color_edges_of
from plantorv.perception.segmenters.geometric_pieces import colour_pieces, depth_field_of_view
from plantorv.perception.segmenters.geometric_reconcile import piece_stats, reconcile
from plantorv.perception.segmenters.geometric_stacks import split_stacks
from plantorv.perception.segmenters.geometric_supports import hidden_supports
from plantorv.perception.segmenters.geometric_surface import absorb_faces, absorb_specks, surface_segments
from plantorv.perception.segmenters.geometric_texture import segment_texture, texture_share
from plantorv.perception.segmenters.geometric_trays import absorb_rim_pieces, enclosed_regions
from plantorv.perception.surfaces import Surface, concave_creases, flying, surface
from plantorv.perception.surfaces import depth_edges as find_depth_edges
from plantorv.perception.thin import thin_alone

log = get_logger("perception")


class GeometricSegmenter(Backend):
    """Embedded default segmenter; no weights, no network."""

    name = "geometric"
    # Masks from geometry are already object-level; 1080p blocks are ~0.1 % of the image, so the paper's
    # 0.35 % lower bound would drop them (see filters.py).
    default_filters = FilterConfig(min_area_pct=0.01, max_area_pct=15.0, large_area_pct=None)

    def __init__(self, options: BackendOptions | None = None, config: GeometricConfig | None = None,
                 **_: object) -> None:
        super().__init__(options)
        self.config = config or GeometricConfig()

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
        not_table = _chroma_distance(chroma, ref) > cfg.table_chroma
        over = ctx.over_table if ctx.over_table is not None else (
            ctx.table.over_table(ctx.points_camera) if ctx.table is not None else valid)
        sigma = ctx.table.sigma(np.nan_to_num(depth)) if ctx.table is not None else np.full_like(depth, 0.0015)
        raised = valid & (h > np.maximum(np.float32(cfg.min_height_m), np.float32(cfg.min_height_sigmas) * sigma))
        cand = (raised & over) | (~valid & not_table & depth_field_of_view(valid))
        srf = _surface(ctx, cand, cfg)

        jumps = find_depth_edges(depth, sigma, cfg.depth_jump_m, cfg.depth_jump_rel, cfg.depth_jump_sigmas)
        color_edges = color_edges_of(chroma, cfg)
        breaks = srf.full(flying(srf.points, srf.normals, cfg.flying_angle_deg)
                          | concave_creases(srf.points, srf.normals, srf.r, cfg.crease_angle_deg), ctx.shape)
        min_area = max(4, int(cfg.min_area_frac * hh * ww))
        fragment = max(min_area, int(cfg.fragment_frac * hh * ww))
        dark = chroma[..., 2] < cfg.dark_intensity * float(ref[2])
        labels = colour_pieces(cand, valid, raised, depth, chroma,
                               jumps | color_edges | breaks | ~valid, jumps | breaks, dark, fragment, cfg)
        labels = self._reconciled(labels, cand & valid, jumps | breaks, color_edges, chroma, h, depth, plane, srf,
                                  fragment)

        kinds: dict[int, str] = {}
        ab = ctx.points_camera @ plane_basis(plane).astype(np.float32)[:2].T  # (H, W, 2) in the table plane
        labels = enclosed_regions(labels, h, chroma, cfg, kinds, ab)
        _hollow_kinds(labels, h, ab, kinds)
        labels = absorb_rim_pieces(labels, h, chroma, cfg, kinds, ab)
        labels = split_standing(labels, h, cfg, kinds, ab, jumps)
        labels = split_stacks(labels, h, ctx.points_camera, plane, kinds, fragment, chroma)
        labels = absorb_specks(labels, depth, ctx.frame.rig.color.fx, cfg.min_object_area_m2, cfg.alone_area_m2)
        labels = absorb_faces(labels, h, ab, chroma, kinds, cfg.same_color_chroma)
        labels = hidden_supports(labels, h, depth, chroma, ref, sigma, kinds, ctx.frame.rig.color.fx, cfg.table_chroma,
                                 cfg.same_color_chroma)

        on_table = valid & over & (np.abs(h) < np.maximum(3.0 * sigma, 0.003))
        ids = [int(k) for k in np.unique(labels) if k > 0 and int((labels == k).sum()) >= min_area]
        masks = [labels == k for k in ids]
        hints: list[str | None] = [kinds.get(k) for k in ids]
        hulls = outlines(masks, ctx.points_camera, h, np.asarray(plane.normal), ctx.frame.rig.color)
        for m in thin_alone(labels, hulls, chroma, h, on_table, valid & over, sigma, depth, ctx.frame.rig.color.fx,
                            cfg.same_color_chroma):
            masks.append(m)
            hints.append(None)
            hulls.append(m)  # a thin object on its own: its outline is its own patch
        masks = refine_masks(masks, ctx.rgb, on_table, feat=chroma, hulls=hulls)
        segs = [Segment(mask=m, score=1.0, kind_hint=k) for m, k in zip(masks, hints, strict=True)
                if int(m.sum()) >= min_area]
        log.info("geometric: %d segments (%d trays)", len(segs), sum(s.kind_hint == "tray" for s in segs))
        return segs

    def _reconciled(self, pieces: np.ndarray, cand: np.ndarray, discontinuous: np.ndarray, color_edges: np.ndarray,
                    chroma: np.ndarray, h: np.ndarray, depth: np.ndarray, plane: Plane, srf: Surface,
                    fragment: int) -> np.ndarray:
        """Colour pieces merged by the surface segments they lie on (:mod:`geometric_reconcile`)."""
        cfg = self.config
        segments = surface_segments(cand, cand & ~discontinuous, fragment)
        band = max(2, round(min(h.shape) / 240))
        tex = texture_share(pieces, color_edges, band)
        with np.errstate(invalid="ignore"):
            up = srf.full(srf.normals @ np.asarray(plane.normal, np.float32) > np.float32(0.866), h.shape)
        stats = piece_stats(pieces, tex <= cfg.textured, chroma, h, up)
        # Printed: colour edges all over the segment, and most of them inside its pieces rather than on the
        # lines between them (two small blocks, one in front of the other, have a long line and no print).
        printed = (texture_share(segments, color_edges, band) > cfg.printed) & (
            segment_texture(pieces, segments, tex, stats.area) > 0.5 * cfg.printed)
        return reconcile(pieces, segments, stats, printed, depth, same_color=cfg.same_color_chroma, step_px=band)


def _surface(ctx: FrameContext, cand: np.ndarray, cfg: GeometricConfig) -> Surface:
    """The cloud's normals: the pipeline's when it computed them, else at the candidates' median depth."""
    if ctx.surface is not None:
        return ctx.surface
    z = ctx.depth_m[cand & np.isfinite(ctx.depth_m)]
    return surface(ctx.points_camera, ctx.frame.rig.color.fx, float(np.median(z)) if z.size else float("nan"),
                   cfg.surface_baseline_m)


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
