"""Hard shadows of the directional light, so objects sit on the table as in a photo.

Every visible point sends one ray towards the light. Rays share a direction, so each primitive only
needs testing against the points whose projection along the light falls inside the primitive's
projected outline (a small patch of the image), which keeps this cheap.
"""

from __future__ import annotations

import numpy as np

from plantorv.sim import geometry as g

_EPS = 2e-4  # metres: start shadow rays just off the surface to avoid hitting it
_CELL = 0.01  # metres: grid cell for binning points across the light direction


def _light_basis(light: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(light[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(light, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(light, e1)


def shadowed(points: np.ndarray, normals: np.ndarray, prims: g.Primitives, light: np.ndarray) -> np.ndarray:
    """(N,) True where the segment from a point towards ``light`` (unit vector) hits a primitive."""
    n = points.shape[0]
    out = np.zeros(n, dtype=bool)
    if n == 0:
        return out
    origins = points + _EPS * normals
    e1, e2 = _light_basis(light)
    a, b = origins @ e1, origins @ e2
    along = origins @ light
    # Bin the points on a grid in the plane across the light, so each primitive visits only the
    # points whose light ray passes its projected outline (sorted cell ids + searchsorted per row).
    a0, b0 = a.min(), b.min()
    ca = ((a - a0) / _CELL).astype(np.int64)
    cb = ((b - b0) / _CELL).astype(np.int64)
    ncols = int(cb.max()) + 1
    cell = ca * ncols + cb
    order = np.argsort(cell, kind="stable")
    sorted_cells = cell[order]

    def candidates(outline: np.ndarray) -> np.ndarray:
        pa, pb, pl = outline @ e1, outline @ e2, outline @ light
        r0, r1 = int((pa.min() - a0) // _CELL), int((pa.max() - a0) // _CELL)
        c0, c1 = max(int((pb.min() - b0) // _CELL), 0), min(int((pb.max() - b0) // _CELL), ncols - 1)
        if c1 < c0:
            return np.empty(0, dtype=np.int64)
        rows = np.arange(max(r0, 0), r1 + 1)
        starts = np.searchsorted(sorted_cells, rows * ncols + c0, side="left")
        ends = np.searchsorted(sorted_cells, rows * ncols + c1, side="right")
        if not rows.size or not np.any(ends > starts):
            return np.empty(0, dtype=np.int64)
        idx = order[np.concatenate([np.arange(s0, s1) for s0, s1 in zip(starts, ends, strict=True)])]
        keep = (a[idx] >= pa.min()) & (a[idx] <= pa.max()) & (b[idx] >= pb.min()) & (b[idx] <= pb.max())
        keep &= (along[idx] < pl.max()) & ~out[idx]
        return idx[keep]

    for i in range(prims.box_owner.size):
        c, rot, half = prims.box_center[i], prims.box_rot[i], prims.box_half[i]
        idx = candidates(g.box_outline_points(c, rot, half, per_edge=2))
        if idx.size == 0:
            continue
        ol = (origins[idx] - c) @ rot
        dl = rot.T @ light
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-half - ol) / dl
            t2 = (half - ol) / dl
        tmin = np.fmin(t1, t2).max(axis=1)
        tmax = np.fmax(t1, t2).min(axis=1)
        out[idx[(tmax >= np.maximum(tmin, 0.0)) & (tmax > 0)]] = True
    for i in range(prims.cyl_owner.size):
        bottom, rad, hgt = prims.cyl_bottom[i], float(prims.cyl_radius[i]), float(prims.cyl_height[i])
        idx = candidates(g.cylinder_outline_points(bottom, rad / np.cos(np.pi / 12), hgt, n=12))  # circumscribed
        if idx.size == 0:
            continue
        o = origins[idx] - bottom
        dx, dy, dz = light
        aa = dx * dx + dy * dy
        bb = 2.0 * (o[:, 0] * dx + o[:, 1] * dy)
        cc = o[:, 0] ** 2 + o[:, 1] ** 2 - rad * rad
        disc = bb * bb - 4.0 * aa * cc
        with np.errstate(invalid="ignore", divide="ignore"):
            root = np.sqrt(disc)
            t_in, t_out = (-bb - root) / (2 * aa), (-bb + root) / (2 * aa)
            # The ray is inside the infinite cylinder for t in [t_in, t_out]; clip by the slab 0 ≤ z ≤ h.
            z0, z1 = (0.0 - o[:, 2]) / dz, (hgt - o[:, 2]) / dz
        lo = np.maximum(np.maximum(t_in, np.fmin(z0, z1)), 0.0)
        hi = np.minimum(t_out, np.fmax(z0, z1))
        out[idx[(disc >= 0) & (hi >= lo)]] = True
    return out
