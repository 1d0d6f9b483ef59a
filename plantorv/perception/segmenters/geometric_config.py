"""The geometric segmenter's thresholds, in their own module so that its stages (trays, in-tray objects,
colour pieces) can read them without importing the segmenter that calls them."""

from __future__ import annotations

from dataclasses import dataclass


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
