"""Per-frame ground truth of a rendered world (one JSON file per frame).

Pixel values are in the colour image; ``top_depth_mm`` is the axial depth (colour-camera z) of the
top-face centre (tray: floor centre), which is what a perfect mask-median depth would measure there.
The file embeds the world and the rig, so ``World.load(gt_file)`` rebuilds the scene exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from plantorv.model.base import Frozen, Vec2, Vec3
from plantorv.model.mask import RLEMask
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform
from plantorv.sim.render import RenderResult, RenderSettings
from plantorv.sim.world import World

GT_SCHEMA = "plantorv.sim.gt/1"


class MarkerTruth(Frozen):
    id: int
    object_id: str | None  # None for the world and robot-base markers
    name: str | None
    side_m: float
    T_base_marker: Transform  # noqa: N815 - OpenCV marker frame (x right, y up, z out of the face)
    corners_px: tuple[Vec2, Vec2, Vec2, Vec2] | None  # TL, TR, BR, BL in the colour image (None if behind)


class ObjectTruth(Frozen):
    id: str
    name: str  # the tag
    kind: str
    color: str
    size_m: Vec3
    T_base_object: Transform  # noqa: N815 - origin at the bottom-face centre, z up
    support: str
    held: bool = False
    mask: RLEMask  # visible pixels in the colour image
    visible_px: int
    bbox: tuple[int, int, int, int] | None  # [x, y, w, h] of the visible mask
    top_center_base_m: Vec3
    top_center_px: Vec2 | None  # [u, v]; None if it projects behind the camera
    top_depth_mm: float | None  # axial, colour camera
    top_center_visible: bool  # the colour ray through top_center_px sees this object
    box_center_base_m: Vec3  # axis-aligned box in the base frame
    box_extent_m: Vec3
    marker_id: int | None = None


class FrameTruth(Frozen):
    schema_version: str = GT_SCHEMA
    frame: int
    source: str  # sim:... string that rebuilds the world (see plantorv.sim.scenes.load_world)
    labels: tuple[str, ...]
    objects: tuple[ObjectTruth, ...]
    markers: tuple[MarkerTruth, ...] = ()
    marker_dictionary: str = "DICT_6X6_250"
    marker_side_m: float
    rig: RGBDRig
    settings: RenderSettings
    world: dict[str, Any]

    def object(self, oid: str) -> ObjectTruth:
        for o in self.objects:
            if o.id == oid:
                return o
        raise KeyError(oid)


def _vec(a: np.ndarray) -> tuple[float, ...]:
    return tuple(float(x) for x in np.asarray(a).ravel())


def ground_truth(world: World, rig: RGBDRig, result: RenderResult, settings: RenderSettings,
                 frame: int = 1, source: str = "") -> FrameTruth:
    """Assemble the ground truth of one rendered frame."""
    assert rig.T_base_camera is not None
    t_cam_base = rig.T_base_camera.inverse()
    owner = result.color_hits.owner
    h, w = owner.shape
    marker_of = {m.object_id: m.id for m in result.markers if m.object_id}
    placed_index = {o.id: i for i, o in enumerate(world.placed)}
    objects = []
    for o in world.objects:
        idx = placed_index.get(o.id)
        mask = owner == idx if idx is not None else np.zeros((h, w), bool)
        rle = RLEMask.encode(mask)
        top = o.top_center()
        pc = t_cam_base.apply(top)
        uv = rig.color.project(pc[None, :])[0] if pc[2] > 1e-6 else None
        visible = False
        if uv is not None and np.all(np.isfinite(uv)):
            ui, vi = int(round(uv[0])), int(round(uv[1]))
            visible = idx is not None and 0 <= ui < w and 0 <= vi < h and bool(owner[vi, ui] == idx)
        lo, hi = o.aabb()
        objects.append(
            ObjectTruth(
                id=o.id,
                name=o.name,
                kind=o.kind,
                color=o.color,
                size_m=o.size_m,
                T_base_object=o.pose(),
                support=o.support,
                held=idx is None,
                mask=rle,
                visible_px=rle.area,
                bbox=rle.bbox(),
                top_center_base_m=_vec(top),  # type: ignore[arg-type]
                top_center_px=_vec(uv) if uv is not None and np.all(np.isfinite(uv)) else None,  # type: ignore[arg-type]
                top_depth_mm=float(pc[2] * 1000.0) if pc[2] > 1e-6 else None,
                top_center_visible=visible,
                box_center_base_m=_vec((lo + hi) / 2),  # type: ignore[arg-type]
                box_extent_m=_vec(hi - lo),  # type: ignore[arg-type]
                marker_id=marker_of.get(o.id),
            )
        )
    markers = []
    for m in result.markers:
        pc = t_cam_base.apply(m.corners_base())
        corners = None
        if np.all(pc[:, 2] > 1e-6):
            px = rig.color.project(pc)
            corners = tuple(_vec(p) for p in px) if np.all(np.isfinite(px)) else None
        markers.append(MarkerTruth(id=m.id, object_id=m.object_id, name=m.name, side_m=m.side_m,
                                   T_base_marker=m.pose(), corners_px=corners))  # type: ignore[arg-type]
    return FrameTruth(
        frame=frame,
        source=source,
        labels=tuple(world.labels),
        objects=tuple(objects),
        markers=tuple(markers),
        marker_side_m=settings.marker_side_m,
        rig=rig,
        settings=settings,
        world=world.to_dict(),
    )


def load_truth(text: str) -> FrameTruth:
    return FrameTruth.model_validate_json(text)
