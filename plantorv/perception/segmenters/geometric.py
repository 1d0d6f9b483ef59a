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

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from plantorv.logs import get_logger
from plantorv.model.scene import Plane
from plantorv.perception.base import BackendOptions, FrameContext, Segment
from plantorv.perception.filters import FilterConfig
from plantorv.perception.hollow import HollowConfig, is_hollow, measure_window, window
from plantorv.perception.plane import fit_support_plane, heights, plane_basis
from plantorv.perception.refine import outlines, refine_masks
from plantorv.perception.segmenters.geometric_chroma import chroma_distance as _chroma_distance
from plantorv.perception.segmenters.geometric_chroma import chromaticity as _chromaticity
from plantorv.perception.segmenters.geometric_instray import split_standing
from plantorv.perception.segmenters.geometric_pieces import color_edges as color_edges_of
from plantorv.perception.segmenters.geometric_pieces import colour_pieces, depth_field_of_view
from plantorv.perception.segmenters.geometric_reconcile import piece_stats, reconcile
from plantorv.perception.segmenters.geometric_stacks import split_stacks
from plantorv.perception.segmenters.geometric_surface import absorb_specks, surface_segments
from plantorv.perception.segmenters.geometric_texture import segment_texture, texture_share
from plantorv.perception.segmenters.geometric_trays import absorb_rim_pieces, enclosed_regions
from plantorv.perception.surfaces import Surface, concave_creases, flying, surface
from plantorv.perception.surfaces import depth_edges as find_depth_edges
from plantorv.perception.thin import thin_alone

log = get_logger("perception")


@dataclass(frozen=True, slots=True)
class GeometricConfig:
    min_height_m: float = 0.012  # above the table noise band and a tray floor (5 mm + noise) ...
    min_height_sigmas: float = 4.0  # ... and four noise σ(z) of the sensor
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
    crease_angle_deg: float = 40.0  # normals turning towards each other by more: a concave crease
    min_object_area_m2: float = 4e-4  # an object shows at least 4 cm² of surface (a 3 cm block shows 9+)
    alone_area_m2: float = 1e-3  # ... and 10 cm² when it touches nothing (seen whole)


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
