"""Anti-aliased edges for the colour photo: re-cast a few sub-pixel rays where the image has an edge.

A real lens and sensor average light over each pixel, so object outlines and face creases come out
as blends, not stair-steps. Only pixels whose owner or surface orientation differs from a neighbour
are supersampled (a few percent of the frame); ground-truth masks stay defined at pixel centres.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from plantorv.model.camera import CameraIntrinsics
from plantorv.model.transform import Transform
from plantorv.sim import geometry as g
from plantorv.sim.raycast import Hits, _cast_box, _cast_cylinder, _cast_ground, pixel_bounds

# A rotated 2×2 grid (sample offsets in pixels): good edge coverage for four rays.
_OFFSETS = np.array([[-0.125, -0.375], [0.375, -0.125], [0.125, 0.375], [-0.375, 0.125]])


def edge_pixels(hits: Hits, shadow: np.ndarray | None = None) -> np.ndarray:
    """(H, W) True where the owner, the face normal or the shadow changes towards a 4-neighbour."""
    own, n = hits.owner, hits.normal
    if shadow is not None:
        own = own * 2 + shadow  # a shadow boundary is an edge too
    edge = np.zeros(own.shape, dtype=bool)
    for axis in (0, 1):
        a = [slice(None)] * 2
        b = [slice(None)] * 2
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        diff = (own[tuple(a)] != own[tuple(b)]) | (np.einsum("...c,...c->...", n[tuple(a)], n[tuple(b)]) < 0.95)
        edge[tuple(a)] |= diff
        edge[tuple(b)] |= diff
    return edge


def cast_samples(prims: g.Primitives, cam: CameraIntrinsics, t_base_cam: Transform, uv: np.ndarray) -> Hits:
    """Nearest hits of rays through arbitrary pixel positions ``uv`` (N, 2)."""
    xy = cam.pixel_to_normalized(uv)
    r, o = t_base_cam.R, t_base_cam.t
    dirs = np.concatenate([xy, np.ones((xy.shape[0], 1))], axis=1) @ r.T
    n = uv.shape[0]
    t = np.full(n, np.inf)
    owner = np.full(n, g.OWNER_NONE, dtype=np.int32)
    normal = np.zeros((n, 3), dtype=np.float32)
    _cast_ground(o, dirs, t, owner, normal)
    t_cam_base = t_base_cam.inverse()

    def select(outline: np.ndarray) -> np.ndarray | None:
        sl = pixel_bounds(outline, cam, t_cam_base)
        if sl is None:
            return None
        keep = (uv[:, 1] >= sl[0].start - 1) & (uv[:, 1] < sl[0].stop) & (uv[:, 0] >= sl[1].start - 1) & (uv[:, 0] < sl[1].stop)
        idx = np.flatnonzero(keep)
        return idx if idx.size else None

    for i in range(prims.box_owner.size):
        c, rot, half = prims.box_center[i], prims.box_rot[i], prims.box_half[i]
        idx = select(g.box_outline_points(c, rot, half))
        if idx is not None:
            tt, ow, nn = t[idx], owner[idx], normal[idx]
            _cast_box(o, dirs[idx], c, rot, half, int(prims.box_owner[i]), tt, ow, nn)
            t[idx], owner[idx], normal[idx] = tt, ow, nn
    for i in range(prims.cyl_owner.size):
        b, rad, hgt = prims.cyl_bottom[i], float(prims.cyl_radius[i]), float(prims.cyl_height[i])
        idx = select(g.cylinder_outline_points(b, rad, hgt))
        if idx is not None:
            tt, ow, nn = t[idx], owner[idx], normal[idx]
            _cast_cylinder(o, dirs[idx], b, rad, hgt, int(prims.cyl_owner[i]), tt, ow, nn)
            t[idx], owner[idx], normal[idx] = tt, ow, nn
    return Hits(t=t, owner=owner, normal=normal, origin=o, dirs=dirs)


def antialias(
    image: np.ndarray,
    hits: Hits,
    prims: g.Primitives,
    cam: CameraIntrinsics,
    t_base_cam: Transform,
    shade_samples: Callable[[Hits], np.ndarray],
    shadow: np.ndarray | None = None,
) -> np.ndarray:
    """Replace edge pixels of the shaded ``image`` (H, W, 3 in [0, 1]) by the mean of sub-pixel samples.

    ``shade_samples`` turns the hits of a flat list of rays into their (N, 3) colours.
    """
    vv, uu = np.nonzero(edge_pixels(hits, shadow))
    if vv.size == 0:
        return image
    k = _OFFSETS.shape[0]
    uv = np.stack([(uu[:, None] + _OFFSETS[None, :, 0]).ravel(), (vv[:, None] + _OFFSETS[None, :, 1]).ravel()], axis=1)
    samples = cast_samples(prims, cam, t_base_cam, uv)
    colours = shade_samples(samples).reshape(vv.size, k, 3)
    out = image.copy()
    out[vv, uu] = colours.mean(axis=1)
    return out
