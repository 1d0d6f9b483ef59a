"""Geometry first, colour as a weak cue: surfaces make the objects, uniform colours may split them.

The ``geometric`` segmenter cuts twice. Its *colour pieces* (:mod:`geometric_pieces`) are cut by depth
jumps, surface edges and colour edges; its *surface segments* (:mod:`geometric_surface`) by depth jumps
and surface edges alone. Print and texture cut a real object into many colour pieces, but its surface is
one. :func:`reconcile` merges the colour pieces by the surface segment they lie on, unless two or more
of them are *uniform* — their interior nearly free of colour edges (:mod:`geometric_texture`) — and
something besides colour says they are two objects: one is stacked on the other, a depth step lies
between them, or they are joined only through a bottleneck (smeared depth bridging two objects). Two
uniformly coloured blocks stacked stay apart where nothing but colour separates them; a printed box, a
labelled can or a patterned cup stays whole.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from plantorv.perception.segmenters.geometric_chroma import piece_distance


def _contacts(labels: np.ndarray, other: np.ndarray) -> np.ndarray:
    """(n_labels, n_other) counts of 4-neighbour pixel pairs between ``labels`` and ``other`` (both > 0)."""
    n, m = int(labels.max()) + 1, int(other.max()) + 1
    out = np.zeros((n, m), dtype=np.int64)
    for a, b in ((labels[:, :-1], other[:, 1:]), (labels[:, 1:], other[:, :-1]),
                 (labels[:-1], other[1:]), (labels[1:], other[:-1])):
        sel = (a > 0) & (b > 0) & (a != b) if labels is other else (a > 0) & (b > 0)
        np.add.at(out, (a[sel], b[sel]), 1)
    return out


@dataclass(frozen=True, slots=True)
class PieceStats:
    """What :func:`reconcile` knows of every colour piece (index = piece label)."""

    uniform: np.ndarray  # bool: interior nearly free of colour edges
    area: np.ndarray  # pixels
    color: np.ndarray  # (n, 3) median chromaticity features
    low: np.ndarray  # 25th percentile of height above the table (NaN: too few points): robust to smeared edges
    high: np.ndarray  # 90th percentile
    up: np.ndarray  # share of its points whose surface faces up (a top face rather than a side)


def piece_stats(pieces: np.ndarray, uniform: np.ndarray, feat: np.ndarray, h: np.ndarray, up: np.ndarray
                ) -> PieceStats:
    """``up``: (H, W) bool, the surface at the pixel faces up."""
    n = int(pieces.max()) + 1
    area = np.bincount(pieces.ravel(), minlength=n)
    up_share = np.bincount(pieces[up], minlength=n) / np.maximum(area, 1)
    color = np.zeros((n, 3), np.float32)
    low = np.full(n, np.nan)
    high = np.full(n, np.nan)
    for k, sl in enumerate(ndimage.find_objects(pieces), start=1):
        if sl is None:
            continue
        m = pieces[sl] == k
        color[k] = np.median(feat[sl][m], axis=0)
        hv = h[sl][m]
        hv = hv[np.isfinite(hv)]
        if hv.size >= 10:
            low[k], high[k] = np.quantile(hv, [0.25, 0.9])
    return PieceStats(uniform=uniform, area=area, color=color, low=low, high=high, up=up_share)


def _stacked(st: PieceStats, a: int, b: int, tol_m: float, thick_m: float) -> bool:
    """One piece rests on the other: its low points are about at or above the other's top, and it is an
    object, not a lid or a top face of another colour: its own top rises at least ``thick_m`` above the
    other's, or it shows mostly sides (a block half hidden under the one above it)."""
    if not (np.isfinite(st.low[a]) and np.isfinite(st.low[b])):
        return False  # a piece without depth (a shiny lid, dark plastic) is part of what it touches

    def on(u: int, v: int) -> bool:
        return bool(st.low[u] >= st.high[v] - tol_m and (st.high[u] >= st.high[v] + thick_m or st.up[u] < 0.25))

    return on(a, b) or on(b, a)


def _boundary_step(pieces: np.ndarray, depth: np.ndarray, a: int, b: int, k: int) -> float:
    """Median depth step across the outline pieces ``a`` and ``b`` share, measured ``k`` pixels to either
    side of it (NaN when they share no outline with depth on both sides)."""
    steps: list[np.ndarray] = []
    hh, ww = pieces.shape
    for axis in (0, 1):
        lo_lab = pieces[:, :-1] if axis == 1 else pieces[:-1]
        hi_lab = pieces[:, 1:] if axis == 1 else pieces[1:]
        for first, second in ((a, b), (b, a)):
            ys, xs = np.nonzero((lo_lab == first) & (hi_lab == second))
            if ys.size == 0:
                continue
            if axis == 1:
                y0, x0, y1, x1 = ys, np.clip(xs - k, 0, ww - 1), ys, np.clip(xs + 1 + k, 0, ww - 1)
            else:
                y0, x0, y1, x1 = np.clip(ys - k, 0, hh - 1), xs, np.clip(ys + 1 + k, 0, hh - 1), xs
            steps.append(np.abs(depth[y0, x0] - depth[y1, x1]))
    if not steps:
        return float("nan")
    v = np.concatenate(steps)
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else float("nan")


def _min_cut(cap: np.ndarray, src: int, dst: int) -> tuple[float, np.ndarray]:
    """Max flow = min cut between two nodes of a small undirected graph (Edmonds–Karp on the dense
    capacity matrix); returns the cut's value and the nodes on the source side."""
    n = cap.shape[0]
    res = cap.astype(np.float64).copy()
    flow: float = 0.0
    while True:
        parent = np.full(n, -1)
        parent[src] = src
        queue = [src]
        while queue and parent[dst] < 0:
            u = queue.pop(0)
            for nb in np.flatnonzero((res[u] > 0) & (parent < 0)):
                parent[nb] = u
                queue.append(int(nb))
        if parent[dst] < 0:
            return flow, parent >= 0
        path = [dst]
        while path[-1] != src:
            path.append(int(parent[path[-1]]))
        bottleneck = float(min(res[parent[w], w] for w in path[:-1]))
        for w in path[:-1]:
            res[parent[w], w] -= bottleneck
            res[w, parent[w]] += bottleneck
        flow += bottleneck


def _perimeters(labels: np.ndarray) -> np.ndarray:
    """4-neighbour pixel pairs on each label's outline (to other labels, background or the image edge)."""
    n = int(labels.max()) + 1
    p = np.zeros(n, dtype=np.int64)
    pad = np.pad(labels, 1)
    for a, b in ((pad[:, :-1], pad[:, 1:]), (pad[:-1], pad[1:])):
        sel = a != b
        p += np.bincount(a[sel], minlength=n)[:n] + np.bincount(b[sel], minlength=n)[:n]
    return p


def _bridged(members: np.ndarray, keep: np.ndarray, adjacency: np.ndarray, perimeter: np.ndarray,
             st: PieceStats, same_color: float, ratio: float) -> list[np.ndarray]:
    """Split ``members`` (pieces of one surface segment) where two uniform pieces of different colour are
    joined only through a bottleneck: the minimum cut between them in the graph of touching pieces
    (capacities: the length of outline they share) is under ``ratio`` of the smaller one's outline —
    two objects the smeared depth made one surface. Recursive; the parts are returned."""
    local = {int(k): i for i, k in enumerate(members)}
    cap = adjacency[np.ix_(members, members)].astype(np.float64)
    np.fill_diagonal(cap, 0.0)
    pairs = [(int(a), int(b)) for i, a in enumerate(keep) for b in keep[i + 1:]
             if piece_distance(st.color[a], st.color[b]) >= same_color]
    pairs.sort(key=lambda ab: -float(st.area[ab[0]]) * float(st.area[ab[1]]))
    for a, b in pairs:
        value, side = _min_cut(cap, local[a], local[b])
        # No path at all says nothing (the pieces are apart in the image, the surface joins them).
        if 0 < value < ratio * min(perimeter[a], perimeter[b]):
            parts: list[np.ndarray] = []
            for part in (members[side], members[~side]):
                parts.extend(_bridged(part, keep[np.isin(keep, part)], adjacency, perimeter, st, same_color, ratio))
            return parts
    return [members]


def reconcile(pieces: np.ndarray, segments: np.ndarray, st: PieceStats, printed: np.ndarray, depth: np.ndarray,
              *, same_color: float, min_share: float = 0.03, stack_tol_m: float = 0.012, thick_m: float = 0.02,
              step_m: float = 0.01, step_px: int = 2, bridge_ratio: float = 0.2, attach_ratio: float = 0.3
              ) -> np.ndarray:
    """Merge the colour ``pieces`` by the surface ``segments`` they lie on (see the module docstring).

    In one segment the *keepers* are uniform pieces holding at least ``min_share`` of it.

    1. A segment is first cut where two keepers of different colour are joined only through a
       bottleneck (:func:`_bridged`): two objects the smeared depth bridged, possibly through a third.
    2. In each part, unless the segment is ``printed`` (textured as a whole: its colour pieces are
       print), keepers stay apart from keepers of another colour (:func:`piece_distance`, which
       discounts the chromaticity of dark pieces) stacked on or under them (:func:`_stacked`), or a
       depth step of ``step_m`` away across the outline they share (one in front of the other, a jump
       too small for the depth edges); keepers of one colour are one object where they touch. A cap,
       lid or label beside the rest of a surface is part of it.
    3. The other pieces, in clusters of touching ones, join the keeper they share most outline with when
       that is ``attach_ratio`` of the smaller outline of the two, and are an object of their own
       otherwise (the textured pieces of a drill the smeared depth joined to a bowl). A part without
       keepers is one object. Pieces on no segment (no depth) go with the segment they touch most."""
    n = int(pieces.max()) + 1
    if n <= 1 or int(segments.max()) == 0:
        return pieces
    m = int(segments.max()) + 1
    overlap = np.zeros((n, m), dtype=np.int64)
    sel = (pieces > 0) & (segments > 0)
    np.add.at(overlap, (pieces[sel], segments[sel]), 1)
    touch = _contacts(pieces, segments)
    home = np.where(overlap.max(axis=1) > 0, overlap.argmax(axis=1),
                    np.where(touch.max(axis=1) > 0, touch.argmax(axis=1), 0))
    home[0] = 0
    present = st.area > 0
    adjacency = _contacts(pieces, pieces)
    perimeter = _perimeters(pieces)
    lut = np.arange(n, dtype=np.int32)
    for g in np.unique(home[present & (home > 0)]):
        members = np.flatnonzero(present & (home == g))
        members = members[members > 0]
        if members.size < 2:
            continue
        total = float(st.area[members].sum())
        keep = members[st.uniform[members] & (st.area[members] >= min_share * total)]
        for part in _bridged(members, keep, adjacency, perimeter, st, same_color, bridge_ratio):
            _group(part, keep[np.isin(keep, part)], bool(printed[g]), lut, pieces, depth, st, adjacency, perimeter,
                   same_color, stack_tol_m, thick_m, step_m, step_px, bridge_ratio)
    return lut[pieces]


def _group(members: np.ndarray, keep: np.ndarray, printed: bool, lut: np.ndarray, pieces: np.ndarray, depth: np.ndarray,
           st: PieceStats, adjacency: np.ndarray, perimeter: np.ndarray, same_color: float, stack_tol_m: float,
           thick_m: float, step_m: float, step_px: int, attach_ratio: float) -> None:
    """Steps 2 and 3 of :func:`reconcile` for one part of a segment: write each piece's object into ``lut``."""
    root = {int(k): int(k) for k in keep}

    def find(x: int) -> int:
        while root[x] != x:
            x = root[x]
        return x

    for i, a in enumerate(keep):
        for b in keep[i + 1:]:
            if printed:
                apart = False
            elif piece_distance(st.color[a], st.color[b]) < same_color:
                # One colour: one object where they touch; apart when something lies between them (the
                # orange blocks at the bottom and the top of an orange-yellow-orange tower).
                apart = adjacency[a, b] == 0
            else:
                step = _boundary_step(pieces, depth, int(a), int(b), step_px)
                apart = _stacked(st, int(a), int(b), stack_tol_m, thick_m) or bool(np.isfinite(step) and step >= step_m)
            if not apart:
                ra, rb = find(int(a)), find(int(b))
                if ra != rb:
                    root[max(ra, rb)] = min(ra, rb)
    groups = sorted({find(int(k)) for k in keep})
    for k in keep:
        lut[k] = find(int(k))
    rest = np.asarray([int(k) for k in members if int(k) not in root], dtype=np.int64)
    if rest.size == 0:
        return
    if not groups:
        lut[members] = members[int(np.argmax(st.area[members]))]
        return
    # The other pieces, in clusters of touching ones: a cluster joins the keeper it shares most outline
    # with when that is a fair share of its own outline, else it is an object of its own (textured
    # pieces of a drill that the smeared depth joined to a bowl beside it).
    sub = adjacency[np.ix_(rest, rest)] > 0
    cluster = -np.ones(rest.size, dtype=np.int64)
    for i in range(rest.size):
        if cluster[i] >= 0:
            continue
        cluster[i] = i
        stack = [i]
        while stack:
            u = stack.pop()
            for v in np.flatnonzero(sub[u] & (cluster < 0)):
                cluster[v] = i
                stack.append(int(v))
    gidx = np.asarray(groups)
    g_members = [keep[[find(int(k)) == grp for k in keep]] for grp in gidx]
    g_outline = [float(perimeter[gm].sum() - adjacency[np.ix_(gm, gm)].sum()) for gm in g_members]
    for c in np.unique(cluster):
        ks = rest[cluster == c]
        shared = np.array([float(adjacency[np.ix_(ks, gm)].sum()) for gm in g_members])
        outline = float(perimeter[ks].sum() - adjacency[np.ix_(ks, ks)].sum())
        best = int(np.argmax(shared))
        if shared[best] > 0 and shared[best] >= attach_ratio * min(outline, g_outline[best]):
            lut[ks] = gidx[best]
        else:
            lut[ks] = ks[int(np.argmax(st.area[ks]))]
