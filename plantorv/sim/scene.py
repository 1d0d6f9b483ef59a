"""A ground-truth :class:`Scene` straight from a synthetic world (no rendering, no perception).

Lets ``plantorv facts sim:demo:tower`` and the closed loop reason about the sim's exact geometry:
each object's box is its axis-aligned bounding box in the base frame (so a rotated block's box is
a little larger than the block, as a perceived box would be), its footprint and the yaw of its long
side those of the world, as perception measures them.
"""

from __future__ import annotations

import math

import numpy as np

from plantorv.model.rig import RGBDRig
from plantorv.model.scene import ImageSize, ObjectAttributes, Provenance, Scene, SceneObject
from plantorv.sim.source import is_sim_source
from plantorv.sim.world import World


def scene_from_world(world: World, source: str = "", rig: RGBDRig | None = None) -> Scene:
    from plantorv.sim.rig import default_rig

    rig = rig or default_rig()
    cam = rig.color
    T_cam_base = rig.T_base_camera.inverse() if rig.T_base_camera is not None else None  # noqa: N806
    objs = []
    for o in world.placed:
        lo, hi = o.aabb()
        center = (lo + hi) / 2.0
        size = hi - lo
        pos_cam = None
        bbox = (0, 0, 0, 0)
        centroid = (0.0, 0.0)
        depth = None
        if T_cam_base is not None:
            pc = T_cam_base.apply(center)
            pos_cam = (float(pc[0]), float(pc[1]), float(pc[2]))
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            uv = cam.project(T_cam_base.apply(corners))
            if np.all(np.isfinite(uv)):
                u0, v0 = np.clip(uv.min(axis=0), 0, [cam.width - 1, cam.height - 1])
                u1, v1 = np.clip(uv.max(axis=0), 0, [cam.width - 1, cam.height - 1])
                bbox = (int(u0), int(v0), int(u1 - u0), int(v1 - v0))
                c = cam.project(pc[None, :])[0]
                centroid = (float(c[0]), float(c[1]))
                depth = float(pc[2] * 1000.0) if pc[2] > 0 else None
        objs.append(SceneObject(
            id=o.id, tag=o.name, description=f"{o.color} {o.kind}",
            attributes=ObjectAttributes(color=o.color, shape=o.kind),
            bbox=bbox, centroid_px=centroid, depth_mm=depth, depth_method="ground-truth", depth_spread_mm=0.0,
            position_camera_m=pos_cam,
            position_base_m=(float(center[0]), float(center[1]), float(center[2])),
            size_m=(float(size[0]), float(size[1]), float(size[2])), confidence=1.0,
            footprint_m=(max(o.size_m[0], o.size_m[1]), min(o.size_m[0], o.size_m[1])),
            footprint_yaw_rad=_long_side_yaw(o.yaw, o.size_m, o.shape == "cylinder"),
        ))
    return Scene(
        image_size=ImageSize(width=cam.width, height=cam.height), rig=rig, objects=tuple(objs),
        provenance=Provenance(source=source or f"sim:{world.name}", depth_method="ground-truth",
                              labels=tuple(world.labels)),
    )


def _long_side_yaw(yaw: float, size: tuple[float, float, float], round_: bool) -> float:
    """The yaw of the footprint's long side in (-π, π], as perception reports it (0 for a cylinder)."""
    if round_:
        return 0.0
    y = yaw if size[0] >= size[1] else yaw + math.pi / 2.0
    return math.atan2(math.sin(y), math.cos(y))


def load_scene_or_sim(arg: str) -> Scene:
    """A scene file path, or a ``sim:...`` source string (``sim:demo:tower``) turned into a GT scene."""
    if is_sim_source(arg):
        from plantorv.sim.scenes import load_world

        return scene_from_world(load_world(arg), arg)
    from plantorv.io.scenefile import load_scene

    return load_scene(arg)
