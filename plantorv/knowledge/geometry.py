"""Where the knowledge base measures from: the working frame, the table height, regions between trays.

Base frame (z up) whenever the scene knows it. A camera-frame-only scene (no ``T_base_camera``) is
re-expressed in a *table frame* built from ``Scene.support_plane``: z along the plane normal (up,
towards the camera), origin at the plane point nearest the camera, so heights above the table are
plain z values and the same rules apply. In that case ``size_m`` is read as (width, depth, height)
relative to the table (x, y along the table, z up from it): that is the only reading under which
"the box's bottom is the surface it rests on" holds for a tilted camera, and re-projecting
camera-axis extents would inflate a 40 mm cube seen at 30° to ~75 mm of height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from plantorv.errors import KnowledgeError
from plantorv.model.base import Vec3
from plantorv.model.scene import Plane, Scene, SceneObject
from plantorv.model.transform import Transform

# Regions between two trays (documented here because they are computed in Python, then given to
# clingo as region_center/region_radius facts): a disc on the table midway between the trays' facing
# edges, radius = half the gap minus BETWEEN_MARGIN_M, capped at BETWEEN_MAX_RADIUS_M. Trays closer
# than 2 * (BETWEEN_MIN_RADIUS_M + BETWEEN_MARGIN_M) have no region; trays whose facing edges are more
# than BETWEEN_MAX_GAP_M apart are not "the two trays" of anything (and this keeps regions linear).
BETWEEN_MARGIN_M = 0.01
BETWEEN_MIN_RADIUS_M = 0.02
BETWEEN_MAX_RADIUS_M = 0.10
BETWEEN_MAX_GAP_M = 0.8

FrameName = Literal["base", "camera"]


@dataclass(frozen=True)
class WorkFrame:
    """Maps an object's scene coordinates into the frame the facts are written in."""

    name: FrameName
    T_work_source: Transform  # noqa: N815 - source = base frame (identity) or colour camera
    table_z_m: float | None  # known table height in the work frame, None = estimate from objects

    def point(self, p: Vec3) -> np.ndarray:
        return self.T_work_source.apply(np.asarray(p, dtype=float))

    def extent(self, s: Vec3) -> np.ndarray:
        """Work-frame extents: base-frame sizes as they are; camera-mode sizes are table-relative already."""
        return np.asarray(s, dtype=float)

    def back(self, p: np.ndarray) -> Vec3:
        """A work-frame point in the scene's own frame (base, or colour camera)."""
        q = self.T_work_source.inverse().apply(p)
        return (float(q[0]), float(q[1]), float(q[2]))


def _table_from_plane(plane: Plane) -> Transform:
    """T_table_camera: z = plane normal, origin at the plane point nearest the camera."""
    n = np.asarray(plane.normal, dtype=float)
    norm = float(np.linalg.norm(n))
    if not math.isfinite(norm) or norm < 1e-9:
        raise KnowledgeError("scene support_plane has a zero normal; re-run perception to fit the table plane")
    n = n / norm
    d = plane.d / norm
    p0 = -d * n
    ex = np.array([1.0, 0.0, 0.0])
    x = ex - float(ex @ n) * n
    if np.linalg.norm(x) < 1e-6:  # camera x along the normal: use camera y instead
        ey = np.array([0.0, 1.0, 0.0])
        x = ey - float(ey @ n) * n
    x /= np.linalg.norm(x)
    y = np.cross(n, x)
    R = np.vstack([x, y, n])  # noqa: N806 - rows are table axes in camera coordinates
    return Transform.from_rt(R, -R @ p0)


def _plane_height_in_base(plane: Plane, T_base_camera: Transform) -> float:  # noqa: N803
    n = np.asarray(plane.normal, dtype=float)
    n = n / np.linalg.norm(n)
    p0 = -(plane.d / float(np.linalg.norm(plane.normal))) * n
    return float(T_base_camera.apply(p0)[2])


def work_frame(scene: Scene) -> WorkFrame:
    """Base frame when any position is in the base frame or the rig knows T_base_camera, else table frame."""
    T = scene.rig.T_base_camera if scene.rig is not None else None  # noqa: N806
    has_base = any(o.position_base_m is not None for o in scene.objects)
    if T is not None or has_base:
        table = None
        if scene.support_plane is not None and T is not None:
            table = _plane_height_in_base(scene.support_plane, T)
        return WorkFrame("base", Transform.identity(), table)
    if scene.support_plane is not None:
        return WorkFrame("camera", _table_from_plane(scene.support_plane), 0.0)
    # No plane: camera y points down in the image, so "up" is -y; heights are then only as good as
    # the camera is level. Stated in the facts (frame(camera)) and by explain.
    flip = Transform.from_rt(np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]), np.zeros(3))
    return WorkFrame("camera", flip, None)


def object_source_position(obj: SceneObject, scene: Scene, frame: WorkFrame) -> Vec3 | None:
    """The object's position in the frame ``frame`` maps from (base, or colour camera)."""
    if frame.name == "base":
        if obj.position_base_m is not None:
            return obj.position_base_m
        T = scene.rig.T_base_camera if scene.rig is not None else None  # noqa: N806
        if obj.position_camera_m is not None and T is not None:
            q = T.apply(np.asarray(obj.position_camera_m, dtype=float))
            return (float(q[0]), float(q[1]), float(q[2]))
        return None
    return obj.position_camera_m


def estimate_table_z(bottoms: list[float], tol_m: float) -> float:
    """Table height from object bottoms: the median of the densest cluster (ties → the lowest).

    Trays and most objects rest on the table, so their bottoms form the biggest cluster; one object
    with a bad depth does not move the table (as taking the minimum would).
    """
    if not bottoms:
        return 0.0
    b = np.sort(np.asarray(bottoms, dtype=float))
    counts = [int(np.count_nonzero(np.abs(b - v) <= tol_m)) for v in b]
    best = b[int(np.argmax(counts))]  # argmax takes the first = lowest on ties
    return float(np.median(b[np.abs(b - best) <= tol_m]))


@dataclass(frozen=True)
class RegionGeom:
    symbol: str
    refs: tuple[str, str]
    center: np.ndarray  # work frame, metres, z = table height
    radius: float


def between_regions(trays: list[tuple[str, np.ndarray, np.ndarray]], table_z: float) -> list[RegionGeom]:
    """Regions between every pair of trays ``(symbol, centre, extents)`` that has room between them."""
    out: list[RegionGeom] = []
    if len(trays) < 2:
        return out
    centers = np.array([c[:2] for _, c, _ in trays])
    halves = np.array([e[:2] / 2.0 for _, _, e in trays])
    diff = centers[None, :, :] - centers[:, None, :]
    dist = np.linalg.norm(diff, axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = diff / dist[:, :, None]
        au = np.abs(u)
        # distance from each box centre to its own outline along u (towards the other tray)
        t_own = np.minimum(halves[:, None, 0] / au[:, :, 0], halves[:, None, 1] / au[:, :, 1])
        t_other = np.minimum(halves[None, :, 0] / au[:, :, 0], halves[None, :, 1] / au[:, :, 1])
        gap = dist - t_own - t_other
    ok = (gap <= BETWEEN_MAX_GAP_M) & (gap >= 2 * (BETWEEN_MIN_RADIUS_M + BETWEEN_MARGIN_M)) & (dist > 1e-9)
    for i, j in zip(*np.nonzero(np.triu(ok, k=1)), strict=True):
        a, b = (i, j) if trays[i][0] < trays[j][0] else (j, i)
        g = float(gap[i, j])
        mid = centers[i] + u[i, j] * (float(t_own[i, j]) + g / 2.0)
        radius = min(g / 2.0 - BETWEEN_MARGIN_M, BETWEEN_MAX_RADIUS_M)
        sa, sb = trays[a][0], trays[b][0]
        out.append(RegionGeom(f"between_{sa}_{sb}", (sa, sb), np.array([mid[0], mid[1], table_z]), radius))
    return sorted(out, key=lambda r: r.symbol)
