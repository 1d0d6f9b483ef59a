"""Of two level planes, the nearer is the table only when it is a surface of its own (issue #14: a sim
photo after stacking had RANSAC's second plane be the table seen again at a 2.6° tilt, and was refused
as "no flat table in view")."""

from __future__ import annotations

import math

import numpy as np

from plantorv.perception.table import TableConfig, _apart_and_level


def _plane(n: tuple[float, float, float], d: float) -> tuple[np.ndarray, float, float]:
    v = np.asarray(n, dtype=np.float32)
    return v / np.linalg.norm(v), d, 0.0


def _cloud(rng: np.random.Generator) -> np.ndarray:
    # A table 0.8 m from the camera (plane z = 0.8, normal towards the camera), 2 mm noise.
    xy = rng.uniform(-0.4, 0.4, size=(20000, 2))
    z = 0.8 + rng.normal(0.0, 0.002, size=20000)
    return np.column_stack([xy, z]).astype(np.float32)


def test_the_table_seen_again_at_a_slight_tilt_is_not_another_surface() -> None:
    pts = _cloud(np.random.default_rng(1))
    best = (*_plane((0.0, 0.0, -1.0), 0.8)[:2], 0.95)
    t = math.radians(2.6)  # crosses the table along x = 0.05 m
    n = np.array([math.sin(t), 0.0, -math.cos(t)], dtype=np.float32)
    d = float(-(n @ np.array([0.05, 0.0, 0.8], dtype=np.float32)))
    tilted = (n, d, 0.32)
    assert not _apart_and_level(tilted, best, pts, TableConfig())


def test_a_table_above_the_floor_is_a_surface_of_its_own() -> None:
    rng = np.random.default_rng(2)
    floor = _cloud(rng) * np.array([2.0, 2.0, 1.0], dtype=np.float32) + np.array([0, 0, 0.6], dtype=np.float32)  # z = 1.4
    table = _cloud(rng)
    pts = np.concatenate([floor, table[:12000]])
    best = (*_plane((0.0, 0.0, -1.0), 1.4)[:2], float(np.mean(np.abs(pts[:, 2] - 1.4) < 0.008)))
    nearer = (*_plane((0.0, 0.0, -1.0), 0.8)[:2], float(np.mean(np.abs(pts[:, 2] - 0.8) < 0.008)))
    assert _apart_and_level(nearer, best, pts, TableConfig())
    steep = (*_plane((0.0, -1.0, -0.3), 0.8)[:2], 0.4)
    assert not _apart_and_level(steep, best, pts, TableConfig())
