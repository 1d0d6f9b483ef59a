"""The support plane (the table): RANSAC on the registered point cloud, then a least-squares refit.

RANSAC runs on a random subsample (a few thousand points is plenty for a plane that covers a large part
of the view) with all hypotheses scored in one matrix product. The winner is refined by total least
squares (SVD) on every inlier of the full cloud, twice, with the band tightened the second time. The
normal is oriented towards the camera, so ``height = n·p + d`` is positive above the table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from plantorv.errors import PerceptionError
from plantorv.logs import get_logger
from plantorv.model.scene import Plane

log = get_logger("perception")


@dataclass(frozen=True, slots=True)
class PlaneFitConfig:
    inlier_m: float = 0.008  # RANSAC band (sensor noise + a slightly warped table)
    refine_inlier_m: float = 0.005
    iterations: int = 300
    sample_points: int = 6000
    refine_points: int = 200_000
    min_inlier_fraction: float = 0.15  # of the valid points; below this there is no dominant plane
    seed: int = 0


def _fit_lstsq(points: np.ndarray) -> tuple[np.ndarray, float]:
    # Smallest eigenvector of the 3x3 scatter matrix: the same as the SVD's, far cheaper for many points.
    c = points.mean(axis=0, dtype=np.float64)
    q = points.astype(np.float64) - c
    _, vecs = np.linalg.eigh(q.T @ q)
    n = vecs[:, 0]
    return n, float(-n @ c)


def _oriented(n: np.ndarray, d: float) -> tuple[np.ndarray, float]:
    # The camera origin must be on the positive side: n·0 + d > 0.
    n = n / np.linalg.norm(n)
    return (n, d) if d > 0 else (-n, -d)


def _ransac_one(p: np.ndarray, sample: np.ndarray, cfg: PlaneFitConfig, rng: np.random.Generator
                ) -> tuple[np.ndarray, float] | None:
    m = sample.shape[0]
    if m < 3:
        return None
    tri = rng.integers(0, m, size=(cfg.iterations, 3))
    a, b, c = sample[tri[:, 0]], sample[tri[:, 1]], sample[tri[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    good = norms > 1e-9
    normals = normals[good] / norms[good, None]
    ds = -np.einsum("ij,ij->i", normals, a[good])
    if normals.shape[0] == 0:
        return None
    dist = np.abs(sample @ normals.T + ds)  # (m, hypotheses)
    counts = (dist < cfg.inlier_m).sum(axis=0)
    best = int(np.argmax(counts))
    n, d = normals[best], float(ds[best])
    for band in (cfg.inlier_m, cfg.refine_inlier_m):
        inl = p[np.abs(p @ n + d) < band]
        if inl.shape[0] < 3:
            break
        n, d = _fit_lstsq(inl)
    return _oriented(n, d)


def ransac_planes(points: np.ndarray, config: PlaneFitConfig | None = None, max_planes: int = 1
                  ) -> list[tuple[np.ndarray, float, float]]:
    """Up to ``max_planes`` planes found one after another, each on the points the previous left:
    (unit normal towards the camera, d, share of ``points`` within the inlier band), biggest first.
    ``points``: (N, 3)."""
    cfg = config or PlaneFitConfig()
    p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    p = p[np.isfinite(p[:, 2])]
    rng = np.random.default_rng(cfg.seed)
    if p.shape[0] > cfg.refine_points:  # 200k points pin a plane to far below sensor noise
        p = p[rng.choice(p.shape[0], size=cfg.refine_points, replace=False)]
    rest = p
    out: list[tuple[np.ndarray, float, float]] = []
    for _ in range(max_planes):
        if rest.shape[0] < 50:
            break
        sample = rest[rng.choice(rest.shape[0], size=min(cfg.sample_points, rest.shape[0]), replace=False)]
        found = _ransac_one(rest, sample, cfg, rng)
        if found is None:
            break
        n, d = found
        on = np.abs(p @ n + d) < cfg.inlier_m
        out.append((n, d, float(on.mean())))
        rest = rest[np.abs(rest @ n + d) >= cfg.inlier_m]
    out.sort(key=lambda t: -t[2])
    return out


def fit_support_plane(points: np.ndarray, config: PlaneFitConfig | None = None) -> Plane:
    """``points``: (H, W, 3) or (N, 3) camera-frame points, NaN invalid. The dominant plane."""
    cfg = config or PlaneFitConfig()
    p = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    p = p[np.isfinite(p[:, 2])]
    if p.shape[0] < 50:
        raise PerceptionError(f"only {p.shape[0]} valid depth points: too few to find the table plane")
    planes = ransac_planes(p, cfg, 1)
    if not planes:
        raise PerceptionError("depth points are degenerate (all collinear); cannot find the table plane")
    n, d, frac = planes[0]
    if frac < cfg.min_inlier_fraction:
        raise PerceptionError(
            f"no dominant support plane: best plane holds {frac:.0%} of the depth points "
            f"(need {cfg.min_inlier_fraction:.0%}); is the table in view?"
        )
    log.debug("support plane n=%s d=%.4f inliers=%.1f%%", np.round(n, 4), d, 100 * frac)
    return Plane(normal=(float(n[0]), float(n[1]), float(n[2])), d=d)


def heights(points: np.ndarray, plane: Plane) -> np.ndarray:
    """Signed height above the plane in metres for (H, W, 3) points (NaN where invalid), float32."""
    n = np.asarray(plane.normal, dtype=np.float32)
    return (points @ n + np.float32(plane.d)).astype(np.float32)


def plane_basis(plane: Plane) -> np.ndarray:
    """Rows e1, e2, n: an orthonormal frame with n the plane normal (e1 along camera x projected)."""
    n = np.asarray(plane.normal, dtype=float)
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    return np.stack([e1, e2, n])
