"""The perception pipeline: one RGB-D frame → a :class:`Scene` (grounded object set).

depth source → registered depth + colour-frame point cloud → surface normals
(:mod:`plantorv.perception.surfaces`) → the table, its noise and extent (:mod:`plantorv.perception.table`)
minus the robot's keep-out (:mod:`plantorv.perception.keepout`) → segmenter → mask filters (off the
table, floating, robot, :mod:`plantorv.perception.filters`) → trays by shape
(:mod:`plantorv.perception.hollow`) → annotator → depth grounding → scene objects ``obj_1``… in mask
order. Backends are looked up by name in
:mod:`plantorv.registry`, constructed with ``options=``, ``setup()`` before use and ``close()`` in a
``finally``. An annotator with ``replaces_segmentation = True`` (``vlm-only``) produces the objects
itself through ``perceive_frame(ctx)``; segmenter, filters and grounding are then skipped.
"""

from __future__ import annotations

from contextlib import ExitStack
from typing import Any

import numpy as np

from plantorv import registry
from plantorv.errors import PerceptionError, PlantorvError
from plantorv.logs import get_logger
from plantorv.model.frame import RGBDFrame
from plantorv.model.mask import RLEMask
from plantorv.model.scene import ImageSize, ObjectAttributes, Plane, Provenance, Scene, SceneObject
from plantorv.perception.base import Annotation, BackendOptions, FrameContext, Segment
from plantorv.perception.coincident import coincident
from plantorv.perception.filters import FilterConfig, apply_filters
from plantorv.perception.grounding import DEPTH_METHODS, Grounded, ground
from plantorv.perception.hollow import mark_hollow
from plantorv.perception.keepout import KeepOut, keepout_pixels
from plantorv.perception.plane import fit_support_plane, heights
from plantorv.perception.registration import deproject_image
from plantorv.perception.surfaces import surface
from plantorv.perception.table import fit_table

log = get_logger("perception")


def _open(stack: ExitStack, kind: str, name: str, options: BackendOptions) -> Any:
    cls = registry.load(kind, name)
    backend = cls(options=options)
    backend.setup()
    stack.callback(backend.close)
    return backend


def _depth(frame: RGBDFrame, source: Any) -> np.ndarray:
    d = np.asarray(source.depth(frame), dtype=np.float32)
    c = frame.rig.color
    if d.shape != (c.height, c.width):
        raise PerceptionError(
            f"depth source {source.name!r} returned {d.shape[1]}x{d.shape[0]} depth; the colour image is "
            f"{c.width}x{c.height}"
        )
    d = d.copy()
    d[~(d > 0)] = np.nan
    return d


def make_context(frame: RGBDFrame, depth_m: np.ndarray, labels: tuple[str, ...] | None,
                 plane: Plane | None = None) -> FrameContext:
    pts = deproject_image(depth_m, frame.rig.color)
    return FrameContext(frame=frame, depth_m=depth_m, points_camera=pts, labels=labels, support_plane=plane)


def perceive(
    frame: RGBDFrame,
    *,
    segmenter: str = "geometric",
    annotator: str = "heuristic",
    depth_source: str = "sensor",
    depth_method: str = "mask-median",
    labels: list[str] | tuple[str, ...] | None = None,
    options: BackendOptions | None = None,
    filters: FilterConfig | None = None,
    source: str | None = None,
    keepout: KeepOut | None = None,
) -> Scene:
    """Run the pipeline on ``frame``; ``source`` names the input in the provenance (files, ``sim:...``).
    ``keepout``: the robot's keep-out (:mod:`plantorv.perception.keepout`; with the arm's joint angles
    when the robot backend gives them), by default its base alone; it applies when the rig knows
    ``T_base_camera``."""
    if depth_method not in DEPTH_METHODS:
        raise PerceptionError(f"unknown depth method {depth_method!r}; choose one of {', '.join(DEPTH_METHODS)}")
    opts = options or BackendOptions()
    label_t = tuple(labels) if labels is not None else None
    with ExitStack() as stack:
        seg_b = ann_b = None
        ann_cls = registry.load("annotator", annotator)
        replaces = bool(getattr(ann_cls, "replaces_segmentation", False))
        if not replaces:
            registry.load("segmenter", segmenter)  # fail on a bad name before any work
        dep_b = _open(stack, "depth", depth_source, opts)
        depth_m = _depth(frame, dep_b)
        if not np.isfinite(depth_m).any():
            raise PerceptionError(f"no valid depth in frame {frame.name!r} (all zero or NaN); check the depth image")
        ann_b = _open(stack, "annotator", annotator, opts)
        plane: Plane | None = None
        if replaces:
            ctx = make_context(frame, depth_m, label_t)
            try:
                plane = fit_support_plane(ctx.points_camera)
            except PerceptionError as exc:
                log.info("no support plane: %s", exc)
            objects = list(ann_b.perceive_frame(ctx))
        else:
            seg_b = _open(stack, "segmenter", segmenter, opts)
            ctx = make_context(frame, depth_m, label_t)
            srf = surface(ctx.points_camera, frame.rig.color.fx, float(np.nanmedian(depth_m)))
            table = fit_table(ctx.points_camera, frame.rig.T_base_camera, srf=srf)
            plane = table.plane
            cfg = filters or getattr(seg_b, "default_filters", None) or FilterConfig()
            robot = None
            if cfg.robot_base_radius_m is not None:
                ko = keepout or KeepOut(base_radius_m=cfg.robot_base_radius_m)
                robot = keepout_pixels(ctx.points_camera, frame.rig.T_base_camera, ko)
            over = table.over_table(ctx.points_camera)
            if robot is not None:
                over &= ~robot  # the arm and its base are no object's
            ctx = FrameContext(frame=frame, depth_m=depth_m, points_camera=ctx.points_camera, labels=label_t,
                               support_plane=plane, table=table, over_table=over, surface=srf)
            segments = list(seg_b.segment(ctx))
            h = heights(ctx.points_camera, plane)
            kept, _dropped = apply_filters(segments, cfg, h, robot, over)
            kept = mark_hollow(ctx, kept, h)
            anns = list(ann_b.annotate(ctx, kept)) if kept else []
            if len(anns) != len(kept):
                raise PerceptionError(f"annotator {annotator!r} returned {len(anns)} annotations for {len(kept)} masks")
            grounded = ground(ctx, kept, depth_method, h)
            keep = coincident(grounded, [_confidence(a, g) for a, g in zip(anns, grounded, strict=True)],
                              [s.kind_hint == "tray" or a.shape == "tray" for s, a in zip(kept, anns, strict=True)])
            objects = [_scene_object(n, kept[i], anns[i], grounded[i]) for n, i in enumerate(keep)]
    c = frame.rig.color
    dcam = frame.rig.depth_camera
    prov = Provenance(
        source=source if source is not None else frame.name,
        segmenter=None if replaces else segmenter,
        annotator=annotator,
        depth_source=depth_source,
        depth_method=depth_method,
        labels=label_t,
    )
    try:
        return Scene(
            image_size=ImageSize(width=c.width, height=c.height),
            depth_size=ImageSize(width=dcam.width, height=dcam.height),
            rig=frame.rig,
            support_plane=plane,
            objects=tuple(objects),
            provenance=prov,
        )
    except PlantorvError:
        raise
    except ValueError as exc:  # a backend produced an object the scene schema rejects
        raise PerceptionError(f"the perception result is not a valid scene: {exc}") from exc


def _confidence(ann: Annotation, g: Grounded) -> float:
    return float(min(1.0, max(0.0, min(g.confidence, ann.confidence) if ann.confidence is not None else g.confidence)))


def _scene_object(i: int, seg: Segment, ann: Annotation, g: Grounded) -> SceneObject:
    return SceneObject(
        id=f"obj_{i + 1}",
        tag=ann.tag,
        description=ann.description,
        attributes=ObjectAttributes(color=ann.color, shape=ann.shape, size_class=ann.size_class),
        bbox=g.bbox,
        centroid_px=g.centroid_px,
        depth_mm=g.depth_mm,
        depth_method=g.depth_method,
        depth_spread_mm=g.depth_spread_mm,
        position_camera_m=g.position_camera_m,
        position_base_m=g.position_base_m,
        size_m=g.size_m,
        footprint_m=g.footprint_m,
        footprint_yaw_rad=g.footprint_yaw_rad,
        footprint_cut=g.footprint_cut,
        grasp_px=g.grasp_px,
        grasp_depth_mm=g.grasp_depth_mm,
        confidence=_confidence(ann, g),
        label_hint=seg.label_hint,
        mask=RLEMask.encode(seg.mask),
    )
