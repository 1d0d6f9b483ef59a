"""Stacks of one colour: split a mask at the top faces it shows at more than one height.

Two blocks of the same colour stacked are depth-continuous down their front faces and have no colour
edge between them, so the cuts of :mod:`geometric` leave them one mask. But a top face is upward-facing
and level: where the upper block is smaller than the lower one, or turned on it, a strip of the lower
block's top shows beside it, at a height a whole block below the top. A mask whose upward-facing points
form two such levels (each a sizeable patch, the lower at least a block's height above the table, the two
a block's height apart) is cut by height: points up to the lower level (its top face and side faces) are
the lower object, the rest the upper one. Levels are found on a 5 mm height histogram of the
upward-facing points. Trays are left alone (their floor and rim are two levels by design).

A wider block on a narrower one shows no lower top face at all. Its outline, measured across the line of
sight per 5 mm of height, steps out where the upper block starts: a mask whose upper part is markedly wider
than anything just below it, keeps one width up to a level top face, and is a block's height tall on both
sides is cut there (:func:`overhang_cut`). An open cup flares the same way but ends in a rim, not a lid.

Two blocks of neighbouring colours and like size (orange on brown, pink on red) join in the colour cuts,
whose chromaticity cannot tell a dark block from a shaded face of a bright one, and show neither cue. But
a 5 mm band of the mask at any height holds the same faces of the object, lit the same way: where the
band's colour (chromaticity, or intensity by more than :data:`TONE_STEP`) changes at one height and holds
on both sides for 2 cm, between two block-sized parts under a rectangular lid, two materials meet there
(:func:`colour_cut`). A can's label changes colour too, but its lid is round; a printed carton is larger.
"""

from __future__ import annotations

import cv2
import numpy as np
from scipy import ndimage

from plantorv.model.scene import Plane
from plantorv.perception.geometry import TOP_BAND_M, footprint_rect
from plantorv.perception.plane import plane_basis

UP_COS = 0.95  # |normal · plane normal| above which a point faces up (18°)
MIN_LEVEL_M = 0.025  # a block is at least this tall: the lower level lies this far above the table
MIN_GAP_M = 0.025  # and the upper this far above the lower
BIN_M = 0.005
CUT_ABOVE_M = 0.012  # a two-level mask is cut at most this far above its lower top face
STEP_PX = 3  # half-width of the central differences for normals (1080p; scaled with the image)
LEVEL_FRAC = 4e-5  # a level needs this fraction of the image in upward-facing points
FACE_MIN_LONG_M = 0.04  # the lower top face is at least this long (a block top, not a ledge) ...
FACE_SHARE = 0.02  # ... and shows this share of the upper part's pixels ...
FACE_WIDE_M = 0.06  # ... or is this long
FACE_MIN_PX = 25  # scattered up-facing points (inside a mug) are no face
# A wider block on a narrower one of the same colour hides the lower top face entirely; its outline still
# steps out where the upper one starts. Seen across the line of sight, the part above is at least
# STEP_WIDER_M wider than anything in the STEP_BAND_M below, keeps its width to within STEP_FLAT_M up to
# its top, and both parts are MIN_GAP_M tall.
STEP_WIDER_M = 0.009
FOOT_LOST_M = 0.025
STEP_FLAT_M = 0.006
STEP_BAND_M = 0.02
STEP_SIDE_M = 0.004  # ... and on each side by this much (a block in front would hide one side only)
# ... and the upper part ends in a level top face: this share of its points lie within TOP_BAND_M (the
# top face's band of perception.geometry) of its top
# (a block's lid, ~0.37 seen at 45°; an open cup's rim and inside, which flares the same way, ~0.18).
STEP_TOP_SHARE = 0.25


def up_facing(points: np.ndarray, plane: Plane, k: int) -> np.ndarray:
    """(H, W) bool for an image patch: the surface at each pixel faces up (normals from central
    differences ``k`` pixels apart; the ``k``-pixel border is False)."""
    p = points.astype(np.float32)
    du = np.full_like(p, np.nan)
    dv = np.full_like(p, np.nan)
    du[:, k:-k] = p[:, 2 * k:] - p[:, : -2 * k]
    dv[k:-k] = p[2 * k:] - p[: -2 * k]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1)
    with np.errstate(invalid="ignore"):
        cos = np.abs(n @ np.asarray(plane.normal, np.float32)) / np.maximum(norm, 1e-12)
        return np.asarray(np.isfinite(cos) & (cos > UP_COS))


def _levels(hv: np.ndarray, min_px: int) -> list[float]:
    """Heights of the level patches among upward-facing heights ``hv`` (lowest first)."""
    if hv.size < min_px:
        return []
    edges = np.arange(0.0, float(hv.max()) + 2 * BIN_M, BIN_M)
    hist, _ = np.histogram(hv, bins=edges)
    # A face spans two bins at most (noise ~1–2 mm); sum neighbours so a face split by a bin edge counts whole.
    pair = hist[:-1] + hist[1:]
    levels: list[float] = []
    i = 0
    while i < pair.size:
        if pair[i] >= min_px and (i + 1 >= pair.size or pair[i] >= pair[i + 1]):
            sel = hv[(hv >= edges[i]) & (hv < edges[i + 2])]
            levels.append(float(np.median(sel)))
            i += 2
        else:
            i += 1
    return levels


def _faces(levels: list[float]) -> list[float]:
    """Levels closer than a block's height are one top face (real depth spreads a face over several
    histogram peaks): each run of them counts once, at its highest."""
    out: list[float] = []
    for lv in sorted(levels):
        if out and lv - out[-1] < MIN_GAP_M:
            out[-1] = lv
        else:
            out.append(lv)
    return out


def _face_shows(face: np.ndarray, upper_px: int) -> bool:
    """Is the lower object's top face (table-plane points) the top of an object rather than a ledge of
    the upper part (a bottle's shoulder, the step of a drill): ``FACE_MIN_PX`` points, ``FACE_MIN_LONG_M`` long, and
    either ``FACE_SHARE`` of the upper part's pixels or ``FACE_WIDE_M`` long (a strip of a block's top
    beside a smaller block on it, thin at low resolution; the rim of a bowl under a can)."""
    if face.shape[0] < FACE_MIN_PX:
        return False
    (_, _), (w, hgt), _ = cv2.minAreaRect(face.astype(np.float32))
    long = max(w, hgt)
    return long >= FACE_MIN_LONG_M and (face.shape[0] >= FACE_SHARE * upper_px or long >= FACE_WIDE_M)


def _beside(upper: np.ndarray, lower_face: np.ndarray, share: float = 0.5, margin_m: float = 0.012) -> bool:
    """Does most of the lower top face (table-plane points) show outside the upper part's footprint (its
    convex hull, less ``margin_m`` for depth smeared past the upper part's outline)? On a stack the lower
    object's top shows beside the upper one; inside a cup or bowl the 'lower level' is its floor, seen
    through the opening the rim encloses."""
    if upper.shape[0] < 3 or lower_face.shape[0] == 0:
        return True
    hull = cv2.convexHull((upper * 1000.0).astype(np.float32))
    step = max(1, lower_face.shape[0] // 400)
    depth_in = [cv2.pointPolygonTest(hull, (float(x), float(y)), True) for x, y in lower_face[::step] * 1000.0]
    return float(np.mean(np.asarray(depth_in) > 1000.0 * margin_m)) < share


def _sides(hv: np.ndarray, across: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per height band between ``edges``: the 5th and 95th percentiles of ``across`` (its two edges); NaN
    where a band has too few points to say."""
    band = np.digitize(hv, edges) - 1
    order = np.lexsort((across, band))  # by band, then by ``across`` within it
    ranked, sorted_band = across[order], band[order]
    starts = np.searchsorted(sorted_band, np.arange(edges.size))
    lo = np.full(edges.size - 1, np.nan)
    hi = np.full(edges.size - 1, np.nan)
    for i in range(edges.size - 1):
        a, b = int(starts[i]), int(starts[i + 1])
        if b - a >= 8:
            lo[i] = ranked[a + int(0.05 * (b - a - 1))]
            hi[i] = ranked[a + int(0.95 * (b - a - 1))]
    return lo, hi


def overhang_cut(hv: np.ndarray, ab: np.ndarray) -> float | None:
    """The height where a label's outline steps out on both sides (a wider block resting on a narrower
    one; an object in front hides one side only), or None. ``hv``: heights of its points, ``ab``: their
    table-plane coordinates (camera foot at the origin)."""
    if hv.size < 50:
        return None
    centre = ab.mean(axis=0)
    n = float(np.hypot(*centre))
    if n < 1e-6:
        return None
    side = np.array([-centre[1], centre[0]]) / n  # across the line of sight: both parts show their full width
    bottom, top = float(np.percentile(hv, 2)), float(np.percentile(hv, 98))
    if top - bottom < 2 * MIN_GAP_M:
        return None
    # A foot seen this low may stand on the table, its lowest centimetres lost at grazing angles: the lower
    # part's height counts from the table then.
    floor = bottom if bottom > FOOT_LOST_M else 0.0
    edges = np.arange(np.floor(bottom / BIN_M) * BIN_M, top + BIN_M, BIN_M)
    lo, hi = _sides(hv, ab @ side, edges)
    width = hi - lo
    band = round(STEP_BAND_M / BIN_M)
    last = int(np.searchsorted(edges, top - 2 * BIN_M))  # bands above stop short of the top face's edge
    top_share = float(np.sum(hv >= top - TOP_BAND_M))
    found: float | None = None
    for c in range(1 + band, edges.size):
        cut = float(edges[c])
        if cut < max(floor + MIN_GAP_M, MIN_LEVEL_M) or cut > top - MIN_GAP_M:
            continue
        # A guard band each side of the cut: the step itself smears over a band of mixed heights. The whole
        # upper part, up to its top face, keeps one width (a block; not a mug's handle, not a bowl's
        # taper); below, the overhang hides the top of the lower part's faces by varying amounts.
        b, a = slice(c - 1 - band, c - 1), slice(c + 1, last)
        if a.stop - a.start < 3 or not (np.all(np.isfinite(width[b])) and np.all(np.isfinite(width[a]))):
            step = False
        else:
            step = (float(np.ptp(width[a])) <= STEP_FLAT_M
                    and float(np.median(width[a]) - width[b].max()) >= STEP_WIDER_M
                    and float(lo[b].min() - np.median(lo[a])) >= STEP_SIDE_M
                    and float(np.median(hi[a]) - hi[b].max()) >= STEP_SIDE_M)
        step = step and top_share >= STEP_TOP_SHARE * float(np.count_nonzero(hv > cut))
        if step:
            found = cut
        elif found is not None:
            break  # the highest cut of the first run that passes: the upper block's foot
    return found


TONE_STEP = 1.6  # intensity ratio across the cut (a brown block under an orange one: 2.6)
HUE_STEP = 0.03  # rg-chromaticity distance across the cut
STEADY = 0.35  # each side may vary by this share of the step across it
WINDOW_M = 0.02
LID_FILL = 0.85  # the upper part's top face fills this share of its bounding rectangle (a disc: 0.785)
BLOCK_MAX_M = 0.08  # ... no side of a part longer (a printed carton has colour bands too)


def _step(feat: np.ndarray) -> float:
    """How far apart two band colours are, in steps: 1 = one :data:`TONE_STEP` or :data:`HUE_STEP`."""
    return max(float(np.hypot(*(feat[0, :2] - feat[1, :2]))) / HUE_STEP,
               abs(float(np.log(max(feat[0, 2], 1e-6) / max(feat[1, 2], 1e-6)))) / float(np.log(TONE_STEP)))


def _block_lid(ab: np.ndarray) -> bool:
    """A rectangular top face no longer than a block's."""
    if ab.shape[0] < 10:
        return False
    _, size, _, fill = footprint_rect(ab)
    return 0 < max(size) <= BLOCK_MAX_M and fill >= LID_FILL


def colour_cut(hs: np.ndarray, feat: np.ndarray, ab: np.ndarray) -> float | None:
    """The height where the bands' colour steps between two block-high parts under a rectangular lid, or None."""
    low, top = float(np.percentile(hs, 2)), float(np.percentile(hs, 98))
    if top - low < 2 * MIN_LEVEL_M:
        return None
    edges = np.arange(low + BIN_M, top - TOP_BAND_M, BIN_M)  # the foot and the lit lid left out
    bands = [(z, np.median(feat[(hs >= z) & (hs < z + BIN_M)], axis=0)) for z in edges
             if int(np.count_nonzero((hs >= z) & (hs < z + BIN_M))) >= 20]
    best: tuple[float, float] | None = None
    n = round(WINDOW_M / BIN_M)
    for i in range(n, len(bands) - n):
        z = bands[i][0]  # the band where the colours meet: left out of both sides
        if z - low < MIN_LEVEL_M - BIN_M or top - z < MIN_LEVEL_M:
            continue
        below = np.array([b for _, b in bands[i - n:i]])
        above = np.array([b for _, b in bands[i + 1:i + 1 + n]])
        mb, ma = np.median(below, axis=0), np.median(above, axis=0)
        step = _step(np.stack([mb, ma]))
        steady = max(max(_step(np.stack([b, mb])) for b in below), max(_step(np.stack([a, ma])) for a in above))
        if step > 1.0 and steady < STEADY * step and (best is None or step > best[1]):
            best = (z, step)
    if best is None or best[0] - low > BLOCK_MAX_M or top - best[0] > BLOCK_MAX_M or not _block_lid(ab[hs > top - TOP_BAND_M]):
        return None  # two parts, each a block's size
    return best[0] + BIN_M / 2.0


def _face_cut(levels: list[float], ok: np.ndarray, up: np.ndarray, hs: np.ndarray, ab: np.ndarray) -> float | None:
    """The cut height between two top faces a block apart (the lower one showing beside the upper), or
    None."""
    if len(levels) < 2 or levels[-1] - levels[-2] < MIN_GAP_M:
        return None
    low, high = levels[-2], levels[-1]
    # Above the lower top face's noise, below the upper block's foot — which is at the lower top on a
    # stack, but may be higher on a block of the same colour standing on something else beside it.
    cut = low + min(0.3 * (high - low), CUT_ABOVE_M)
    lower_face = ok & up & (np.abs(hs - low) < 2 * BIN_M)
    upper = ok & (hs > cut)
    if not _face_shows(ab[lower_face], int(upper.sum())):
        return None  # a ledge (a bottle's shoulder, the step of a drill), not the top of another object
    if not _beside(ab[upper], ab[lower_face]):
        return None  # the lower level lies inside the upper part: a cup's or bowl's inside, not a stack
    return cut


def split_stacks(labels: np.ndarray, h: np.ndarray, points: np.ndarray, plane: Plane, kinds: dict[int, str],
                 fragment: int, chroma: np.ndarray | None = None) -> np.ndarray:
    """Cut every non-tray label whose top faces show two levels a block apart into two labels; the lower
    part is examined again (a stack of three)."""
    hh, ww = labels.shape
    min_px = max(8, int(LEVEL_FRAC * hh * ww))
    step = max(1, round(STEP_PX * ww / 1920))
    out = labels.copy()
    nxt = int(labels.max()) + 1
    basis = plane_basis(plane)[:2].T.astype(np.float32)
    queue = [(k, sl) for k, sl in enumerate(ndimage.find_objects(labels), start=1)]
    while queue:
        k, sl = queue.pop()
        if sl is None or kinds.get(k) == "tray":
            continue
        m = out[sl] == k
        hs = h[sl]
        ok = m & np.isfinite(hs)
        if int(ok.sum()) < 2 * fragment:
            continue
        # Normals only where needed: the label's box grown by the difference step.
        y0, y1 = max(0, sl[0].start - step), min(hh, sl[0].stop + step)
        x0, x1 = max(0, sl[1].start - step), min(ww, sl[1].stop + step)
        up = up_facing(points[y0:y1, x0:x1], plane, step)
        up = up[sl[0].start - y0: up.shape[0] - (y1 - sl[0].stop), sl[1].start - x0: up.shape[1] - (x1 - sl[1].stop)]
        upv = hs[ok & up]
        levels = _faces([lv for lv in _levels(upv, min_px) if lv >= MIN_LEVEL_M])
        ab = points[sl] @ basis
        cut = _face_cut(levels, ok, up, hs, ab)
        if cut is None:
            cut = overhang_cut(hs[ok], ab[ok])
        if cut is None and chroma is not None:
            cut = colour_cut(hs[ok], chroma[sl][ok], ab[ok])
        if cut is None:
            continue
        lower = ok & (hs <= cut)
        upper = ok & (hs > cut)
        if int(lower.sum()) < fragment or int(upper.sum()) < fragment:
            continue
        # Pixels of the mask without depth go with the nearer part.
        seeds = np.where(lower, 1, np.where(upper, 2, 0)).astype(np.int32)
        _, idx = ndimage.distance_transform_edt(seeds == 0, return_indices=True)
        part = seeds[idx[0], idx[1]]
        region = out[sl]
        region[m & (part == 1)] = nxt
        queue.append((nxt, sl))
        nxt += 1
    return out
