"""Sub-pixel marker corners from the four outer edges of the marker (``corner_refinement: edges``).

OpenCV's corner refinement looks at a small window around each corner; on markers only 30–60 px wide
it places the corners about 0.2 px inside the square, which shrinks the marker and pushes the posed
depth about 1 % too far. Here each outer edge is located along its normal at many points (where
the intensity profile crosses halfway between its bright and dark sides), a line is fitted through them, and the corners are
the intersections of adjacent lines. The search stays within half a module of the initial edge so it
never locks onto the inner edge of the black border.
"""

from __future__ import annotations

import numpy as np


def _sample(gray: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``gray`` at (..., 2) pixel positions."""
    import cv2

    shape = pts.shape[:-1]
    flat = pts.reshape(-1, 1, 2).astype(np.float32)
    out = cv2.remap(gray, flat[..., 0], flat[..., 1], interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return np.asarray(out, dtype=np.float64).reshape(shape)


def _edge_line(gray: np.ndarray, a: np.ndarray, b: np.ndarray, modules: int) -> tuple[np.ndarray, np.ndarray] | None:
    """Point and unit direction of the edge from corner ``a`` to ``b``, or None if it cannot be found."""
    d = b - a
    length = float(np.hypot(*d))
    if length < 8:
        return None
    t = d / length
    n = np.array([-t[1], t[0]])
    reach = max(1.0, 0.45 * length / modules)
    offs = np.arange(-reach, reach + 1e-9, 0.25)
    ts = np.linspace(0.12, 0.88, max(8, int(length / 1.5)))
    base = a[None, :] + ts[:, None] * d[None, :]
    vals = _sample(gray, base[:, None, :] + offs[None, :, None] * n[None, None, :])
    # The edge is where the profile crosses halfway between its bright and dark plateaus: for an
    # area-sampled step that is exact, while a gradient peak is ill-defined on the 1–2 px ramp.
    lo, hi = vals.min(axis=1), vals.max(axis=1)
    level = (lo + hi) / 2.0
    above = vals >= level[:, None]
    change = above[:, 1:] != above[:, :-1]
    rows_list, off_list = [], []
    for i in np.nonzero((hi - lo) > 20.0)[0]:
        ks = np.nonzero(change[i])[0]
        if ks.size != 1:  # no clean single crossing (another edge in reach): leave this sample out
            continue
        k = int(ks[0])
        v0, v1 = vals[i, k], vals[i, k + 1]
        frac = (level[i] - v0) / (v1 - v0) if v1 != v0 else 0.5
        rows_list.append(i)
        off_list.append(offs[k] + 0.25 * frac)
    if len(rows_list) < 4:
        return None
    rows = np.asarray(rows_list)
    off = np.asarray(off_list)
    pts = base[rows] + off[:, None] * n[None, :]
    # Robust line fit: a few samples may catch a neighbouring edge (sticker rim, a data bit); drop
    # points far from the current line and refit.
    keep = np.ones(len(pts), dtype=bool)
    for _ in range(3):
        centre = pts[keep].mean(axis=0)
        _, _, vt = np.linalg.svd(pts[keep] - centre)
        resid = np.abs((pts - centre) @ np.array([-vt[0][1], vt[0][0]]))
        mad = float(np.median(resid[keep]))
        new_keep = resid <= max(0.15, 3.0 * 1.4826 * mad)
        if new_keep.sum() < 4 or np.array_equal(new_keep, keep):
            break
        keep = new_keep
    centre = pts[keep].mean(axis=0)
    _, _, vt = np.linalg.svd(pts[keep] - centre)
    return centre, vt[0]


def _intersect(p1: np.ndarray, d1: np.ndarray, p2: np.ndarray, d2: np.ndarray) -> np.ndarray | None:
    m = np.column_stack([d1, -d2])
    if abs(np.linalg.det(m)) < 1e-9:
        return None
    s = np.linalg.solve(m, p2 - p1)
    return p1 + s[0] * d1


def refine_corners(gray: np.ndarray, corners: np.ndarray, modules: int = 8) -> np.ndarray:
    """Corners (4, 2) refined from the marker's outer edges; the input is kept where an edge fails."""
    c = np.asarray(corners, dtype=np.float64).reshape(4, 2)
    g = np.asarray(gray, dtype=np.float32)
    lines = [_edge_line(g, c[k], c[(k + 1) % 4], modules) for k in range(4)]
    out = c.copy()
    for k in range(4):
        before, after = lines[(k - 1) % 4], lines[k]  # corner k joins edge k-1 and edge k
        if before is None or after is None:
            continue
        p = _intersect(before[0], before[1], after[0], after[1])
        if p is not None and np.hypot(*(p - c[k])) < 2.0:
            out[k] = p
    return out
