"""The table and what stands on it: support plane, sensor noise, the table's extent, the prism above it.

1. **Plane hypotheses.** RANSAC (:mod:`plantorv.perception.plane`) finds up to ``max_planes`` planes one
   after another, each on the points the previous ones left. The support plane is the one that
   * with ``T_base_camera``: is horizontal in the robot base frame (within ``horizontal_tol_deg``);
   * without it: faces the camera (a table seen from above, not a wall seen edge-on);
   and has the most inliers inside the working range ``range_m``; of parallel planes the nearest one
   holding ``table_over_floor`` of the biggest's inliers wins (a table stands above the floor, which may
   show more points past a small table).
2. **Noise.** The table's residuals give the sensor's depth noise, modelled as σ(z) = ``sigma_1m`` · z²
   (time-of-flight and stereo both grow about so); depth edges and height bands scale with it.
3. **Extent.** Inliers are projected into the plane, rasterised at ``cell_m``, closed over gaps up to
   ``close_m`` (what objects hide), and the biggest piece's convex hull is the table. Clutter that cuts
   the table into pieces is bridged by the closing; a coplanar patch far away (another table, a shelf)
   stays a separate piece and is ignored.
4. **Prism.** A point can belong to an object only if it lies above the table (``heights``) and its
   projection falls inside the hull shrunk by ``margin_m``: floor, chairs, shelves and a wall behind the
   table's edge are outside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from plantorv.errors import PerceptionError
from plantorv.logs import get_logger
from plantorv.model.scene import Plane
from plantorv.model.transform import Transform
from plantorv.perception.plane import PlaneFitConfig, plane_basis, ransac_planes
from plantorv.perception.surfaces import Surface, normals, smooth_points

log = get_logger("perception")


@dataclass(frozen=True, slots=True)
class TableConfig:
    max_planes: int = 3
    min_plane_fraction: float = 0.08  # of the in-range points, for a plane to be a table candidate
    range_m: tuple[float, float] = (0.15, 2.6)  # working range of camera depths
    horizontal_tol_deg: float = 15.0  # with T_base_camera: the table's normal vs the base z axis
    facing_min_cos: float = 0.2  # without: |normal · direction to the plane's points| (no edge-on walls)
    min_sigma_1m_m: float = 0.0008  # noise floor (quantisation, a flat table's own unevenness)
    max_sigma_1m_m: float = 0.012
    cell_m: float = 0.01
    close_m: float = 0.08
    margin_m: float = 0.012
    min_wall_fraction: float = 0.03  # of the in-range points, for another plane to be a wall
    table_over_floor: float = 0.3  # a nearer parallel plane with this share of the biggest's is the table
    min_flatness: float = 0.7  # share of the near inliers in the inner half of the band (real tables: >0.9)
    max_extent_m: float = 6.0  # the raster covers at most this square around the table's centre
    plane: PlaneFitConfig = field(default_factory=PlaneFitConfig)


@dataclass(frozen=True, slots=True, eq=False)
class TableModel:
    """The support plane with its noise and extent. ``basis`` rows: e1, e2 (in the plane), n (up)."""

    plane: Plane
    sigma_1m_m: float
    basis: np.ndarray  # (3, 3)
    origin_ab: tuple[float, float]  # plane coordinates of raster cell (0, 0)
    cell_m: float
    edge_dist: np.ndarray  # (rows, cols) float32: metres from each cell to the hull's edge (0 outside)
    margin_m: float
    hull_ab: np.ndarray  # (K, 2) convex hull in plane coordinates
    inlier_fraction: float
    # Walls: other large planes that stand at or beyond the table's edge, (unit normal, d) each; their
    # points are scenery even where noise projects them just inside the extent.
    walls: tuple[tuple[tuple[float, float, float], float], ...] = ()

    def sigma(self, z: np.ndarray) -> np.ndarray:
        """Depth noise (m) at camera depth ``z`` (m)."""
        return np.float32(self.sigma_1m_m) * np.square(np.asarray(z, dtype=np.float32))

    def plane_coords(self, points: np.ndarray) -> np.ndarray:
        """(..., 2) coordinates of camera points in the table plane."""
        return np.asarray(points @ self.basis[:2].T.astype(np.float32))

    def over_table(self, points: np.ndarray) -> np.ndarray:
        """(...) bool: the point's projection lies on the table, at least the margin plus three noise σ
        of its depth inside the hull's edge (a wall rising at the edge scatters about it); NaN → False."""
        ab = self.plane_coords(points)
        finite = np.isfinite(ab).all(axis=-1)
        ij = np.floor((np.nan_to_num(ab) - np.asarray(self.origin_ab, np.float32)) / np.float32(self.cell_m))
        col, row = ij[..., 0].astype(np.int64), ij[..., 1].astype(np.int64)
        rows, cols = self.edge_dist.shape
        ok = finite & (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        dist = np.zeros(ok.shape, dtype=np.float32)
        dist[ok] = self.edge_dist[row[ok], col[ok]]
        sig = self.sigma(np.nan_to_num(points[..., 2]))
        inside = ok & (dist > np.float32(self.margin_m) + 3.0 * sig)
        for n, d in self.walls:
            with np.errstate(invalid="ignore"):
                inside &= ~(np.abs(points @ np.asarray(n, np.float32) + np.float32(d)) < np.float32(0.005) + 3.0 * sig)
        return np.asarray(inside)


def _candidates(points: np.ndarray, cfg: TableConfig) -> tuple[np.ndarray, list[tuple[np.ndarray, float, float]]]:
    p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    p = p[np.isfinite(p[:, 2])]
    if p.shape[0] < 50:
        raise PerceptionError(f"only {p.shape[0]} valid depth points: too few to find the table plane")
    lo, hi = cfg.range_m
    in_range = p[(p[:, 2] >= lo) & (p[:, 2] <= hi)]
    if in_range.shape[0] < 50:
        raise PerceptionError(
            f"no depth inside the working range {lo:.2f}-{hi:.2f} m ({p.shape[0]} points, median "
            f"{float(np.median(p[:, 2])):.2f} m); is the table in view and the depth in the rig's units?"
        )
    return in_range, ransac_planes(in_range, cfg.plane, cfg.max_planes)


def _acceptable(n: np.ndarray, d: float, pts: np.ndarray, t_base_camera: Transform | None, cfg: TableConfig) -> str:
    """'' when the plane may be a table, else why not."""
    if t_base_camera is not None:
        up = np.asarray(t_base_camera.rotation, dtype=float)[2]  # base z axis in camera coordinates
        tilt = math.degrees(math.acos(min(1.0, abs(float(up @ n)))))
        if tilt > cfg.horizontal_tol_deg:
            return f"tilted {tilt:.0f} deg from the robot base's horizontal"
        return ""
    inl = pts[np.abs(pts @ n + d) < cfg.plane.inlier_m]
    c = inl.mean(axis=0)
    facing = abs(float(n @ c)) / max(float(np.linalg.norm(c)), 1e-9)
    if facing < cfg.facing_min_cos:
        return f"seen edge-on (|cos| {facing:.2f} < {cfg.facing_min_cos})"
    return ""


def _apart_and_level(p: tuple[np.ndarray, float, float], best: tuple[np.ndarray, float, float], pts: np.ndarray,
                     cfg: TableConfig) -> bool:
    """Is ``p`` another level surface (a table above the floor ``best``), not ``best`` seen again at a
    slight tilt? Parallel within 10°, and holding a fair share of points *off* ``best``'s band that lie
    well away from it (a tilted copy crossing the table has its points on the table)."""
    if abs(float(p[0] @ best[0])) <= math.cos(math.radians(10.0)):
        return False
    band = cfg.plane.inlier_m
    on_p = np.abs(pts @ p[0] + np.float32(p[1])) < band
    off_best = np.abs(pts @ best[0] + np.float32(best[1]))
    own = on_p & (off_best >= band)
    if float(own.mean()) < cfg.table_over_floor * best[2]:
        return False
    return float(np.median(off_best[on_p])) > 3 * band


def _check_flat(h: np.ndarray, z: np.ndarray, band: np.ndarray, cfg: TableConfig) -> None:
    """A table is flat to within the sensor's noise: of its near points (nearer than their median) in
    the inlier band, most lie in its inner half (a Gaussian of a few mm; points strewn through the band
    say it is no plane at all: a cluttered scene with no table, or depth in the wrong units)."""
    near = band & (z <= np.median(z[band]))
    if int(near.sum()) < 100:
        return
    flat = float(np.mean(np.abs(h[near]) < 0.5 * cfg.plane.inlier_m))
    if flat < cfg.min_flatness:
        raise PerceptionError(
            f"no flat table in view: the best plane's points scatter through its ±{1000 * cfg.plane.inlier_m:.0f} mm "
            f"band ({flat:.0%} in the inner half, a table gives over {cfg.min_flatness:.0%}); point the camera at the "
            "table, or check the depth image and its units"
        )


def _noise(h: np.ndarray, z: np.ndarray, cfg: TableConfig) -> float:
    """σ(1 m) of σ(z) = σ1·z² from the residuals of the table's points (robust, per depth band)."""
    est: list[tuple[float, int]] = []
    edges = np.quantile(z, np.linspace(0, 1, 7)) if z.size >= 600 else np.array([z.min(), z.max()])
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (z >= a) & (z <= b)
        if sel.sum() < 50:
            continue
        r = h[sel]
        mad = 1.4826 * float(np.median(np.abs(r - np.median(r))))
        zc = float(np.median(z[sel]))
        est.append((mad / (zc * zc), int(sel.sum())))
    if not est:
        return cfg.min_sigma_1m_m
    vals = np.array([e[0] for e in est])
    s = float(np.median(vals))
    return float(np.clip(s, cfg.min_sigma_1m_m, cfg.max_sigma_1m_m))


def _extent(ab: np.ndarray, cfg: TableConfig) -> tuple[tuple[float, float], np.ndarray, np.ndarray]:
    centre = np.median(ab, axis=0)
    half = cfg.max_extent_m / 2
    ab = ab[(np.abs(ab - centre) < half).all(axis=1)]
    lo = ab.min(axis=0) - cfg.close_m
    size = np.ceil((ab.max(axis=0) + cfg.close_m - lo) / cfg.cell_m).astype(int) + 1
    ij = np.floor((ab - lo) / cfg.cell_m).astype(int)
    occ = np.zeros((int(size[1]), int(size[0])), np.uint8)
    np.add.at(occ, (ij[:, 1], ij[:, 0]), 1)
    occ = (occ > 0).astype(np.uint8)
    k = max(3, int(round(cfg.close_m / cfg.cell_m)) | 1)
    closed = cv2.morphologyEx(occ, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(closed, connectivity=8)
    if n <= 1:
        raise PerceptionError("the table plane has no extent (its inliers are scattered); is the table in view?")
    # The biggest piece by the inliers it holds (not by closed area, which favours a sparse far region).
    counts = np.bincount(lab[occ > 0], minlength=n)
    best = int(np.argmax(counts[1:])) + 1
    ys, xs = np.nonzero(lab == best)
    hull_cells = cv2.convexHull(np.stack([xs, ys], axis=1).astype(np.int32))
    region = np.zeros_like(occ)
    cv2.fillConvexPoly(region, hull_cells, 1)
    dist = cv2.distanceTransform(region, cv2.DIST_L2, 5).astype(np.float32) * np.float32(cfg.cell_m)
    hull_ab = (hull_cells.reshape(-1, 2).astype(np.float64) + 0.5) * cfg.cell_m + lo
    return (float(lo[0]), float(lo[1])), dist, hull_ab


def _table_points(points: np.ndarray, n: np.ndarray, d: float, sigma_1m: float, nrm: np.ndarray | None
                  ) -> np.ndarray:
    """The points on the table plane (within three noise σ) whose own surface is level with it (``nrm``,
    the normals at each point, when known): where a wall or a box face crosses the plane its band of
    'inliers' would stretch the extent."""
    p = np.asarray(points, dtype=np.float32)
    h = p @ n.astype(np.float32) + np.float32(d)
    z = np.nan_to_num(p[..., 2])
    on = np.abs(np.nan_to_num(h, nan=1.0)) < np.maximum(3.0 * sigma_1m * z * z, 0.003)
    if nrm is not None:
        with np.errstate(invalid="ignore"):
            on &= (nrm @ n.astype(np.float32)) > np.float32(math.cos(math.radians(25.0)))
    pts = p[on]
    if pts.shape[0] < 50:
        raise PerceptionError("the table plane has too few points on it; is the table in view?")
    return pts


def _walls(planes: list[tuple[np.ndarray, float, float]], table: tuple[np.ndarray, float], pts: np.ndarray,
           basis: np.ndarray, origin: tuple[float, float], dist: np.ndarray, cfg: TableConfig
           ) -> tuple[tuple[tuple[float, float, float], float], ...]:
    """The planes besides the table that are walls: steep to it (over 45°), holding ``min_wall_fraction``
    of the points, and standing at or beyond the table's edge (most of their points project within
    ``margin_m`` of it or outside). A box's face stands on the table, well inside its edge."""
    out: list[tuple[tuple[float, float, float], float]] = []
    tn = table[0]
    rows, cols = dist.shape
    for n, d, share in planes:
        if share < cfg.min_wall_fraction or abs(float(n @ tn)) > math.cos(math.radians(45.0)):
            continue  # too small, or level with the table (the table itself, the floor, a shelf)
        inl = pts[np.abs(pts @ n + np.float32(d)) < cfg.plane.inlier_m]
        ab = inl @ basis[:2].T
        ij = np.floor((ab - np.asarray(origin)) / cfg.cell_m).astype(np.int64)
        ok = (ij[:, 0] >= 0) & (ij[:, 0] < cols) & (ij[:, 1] >= 0) & (ij[:, 1] < rows)
        edge = np.zeros(ab.shape[0], dtype=np.float32)
        edge[ok] = dist[ij[ok, 1], ij[ok, 0]]
        if inl.shape[0] and float(np.mean(edge <= 2 * cfg.margin_m)) >= 0.5:
            out.append(((float(n[0]), float(n[1]), float(n[2])), float(d)))
    return tuple(out)


def fit_table(points: np.ndarray, t_base_camera: Transform | None = None, config: TableConfig | None = None,
              srf: Surface | None = None) -> TableModel:
    """The table under the objects in (H, W, 3) camera points (NaN invalid); a clear error when none.
    ``srf``: the cloud's surface (:func:`plantorv.perception.surfaces.surface`) when already computed;
    the table is fitted on its grid (a plane needs no more than every other pixel of a 1080p frame)."""
    cfg = config or TableConfig()
    p = np.asarray(points, dtype=np.float32)
    if p.ndim == 3:
        if srf is None:
            step = max(1, round(min(p.shape[:2]) / 480))
            grid = np.ascontiguousarray(p[::step, ::step])
            srf = Surface(points=grid, normals=normals(smooth_points(grid, 3), max(2, round(min(grid.shape[:2]) / 120))),
                          r=2, step=step)
        grid_pts, grid_nrm = p[:: srf.step, :: srf.step], srf.normals
    else:
        grid_pts, grid_nrm = p, None
    pts, planes = _candidates(grid_pts, cfg)
    reasons: list[str] = []
    ok: list[tuple[np.ndarray, float, float]] = []
    for n, d, share in planes:
        if share < cfg.min_plane_fraction:
            reasons.append(f"a plane with {share:.0%} of the points is too small")
            continue
        why = _acceptable(n, d, pts, t_base_camera, cfg)
        if why:
            reasons.append(f"a plane with {share:.0%} of the points is {why}")
            continue
        ok.append((n, d, share))
    best = max(ok, key=lambda p: p[2]) if ok else None
    if best is not None:
        # A table stands above the floor: of parallel planes, the one nearer the camera (smaller d) is the
        # table when it holds a fair share of what the biggest holds (the floor seen past a small table).
        level = [p for p in ok if p is best or _apart_and_level(p, best, pts, cfg)]
        best = min(level, key=lambda p: p[1])
    if best is None:
        detail = "; ".join(reasons) if reasons else "no plane found"
        raise PerceptionError(f"no table plane in view ({detail}); point the camera at the table")
    n, d, frac = best
    plane = Plane(normal=(float(n[0]), float(n[1]), float(n[2])), d=float(d))
    basis = plane_basis(plane)
    h = pts @ n.astype(np.float32) + np.float32(d)
    band = np.abs(h) < cfg.plane.inlier_m
    _check_flat(h, pts[:, 2], band, cfg)
    sigma = _noise(h[band], pts[band, 2], cfg)
    ab = _table_points(grid_pts, n, d, sigma, grid_nrm) @ basis[:2].T
    origin, dist, hull = _extent(ab, cfg)
    walls = _walls(planes, (n, d), pts, basis, origin, dist, cfg)
    log.info("table: n=%s d=%.3f, %.0f%% of in-range points, sigma(1 m)=%.1f mm, hull %d vertices",
             np.round(n, 3), d, 100 * frac, 1000 * sigma, hull.shape[0])
    return TableModel(plane=plane, sigma_1m_m=sigma, basis=basis.astype(np.float32), origin_ab=origin,
                      cell_m=cfg.cell_m, edge_dist=dist, margin_m=cfg.margin_m, hull_ab=hull, inlier_fraction=float(frac),
                      walls=walls)
