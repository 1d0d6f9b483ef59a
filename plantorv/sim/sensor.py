"""Depth sensor effects of a continuous-wave time-of-flight camera (Femto Mega / Azure Kinect class).

Values are chosen from published Azure Kinect / Femto Mega characterisations (same Microsoft ToF
module): random error on a diffuse target is ~1–2 mm at 1 m in NFOV mode and grows roughly with the
square of distance (reflected power falls as 1/z²), so σ(z) = ``sigma_1m_mm``·(z / 1 m)²; depth comes
out in whole millimetres; the SDK invalidates "flying pixels" at depth discontinuities (both sides of
the edge); a small fraction of pixels drop out at random (multipath, saturation); very dark surfaces
return too little light, so pixels on them are invalid with a probability that rises as reflectance
falls (a black object keeps some valid pixels); grazing surfaces behave like dark ones.
Reflectance is approximated by the visible luminance of the albedo (the real sensor works at 850 nm).
Every effect is switchable and the random ones draw from one seeded generator.
"""

from __future__ import annotations

import numpy as np

from plantorv.model.base import Frozen

RANGE_M = (0.25, 3.86)  # NFOV unbinned operating range


class DepthEffects(Frozen):
    noise: bool = True
    sigma_1m_mm: float = 1.5
    quantize: bool = True  # round to whole depth units (1 mm); the stored uint16 image is always whole units
    silhouettes: bool = True
    edge_jump_m: float = 0.012  # neighbour difference beyond which a pixel is a flying pixel
    edge_relative: float = 0.02  # ... or beyond this fraction of its depth, whichever is larger
    dropout: float = 0.004  # fraction of valid pixels lost at random
    dark: bool = True
    dark_reflectance: float = 0.15  # below this reflectance the no-return probability starts rising
    dark_max_loss: float = 0.75  # no-return probability at zero reflectance
    grazing_cos: float = 0.12  # |cos(incidence)| below which a surface counts as grazing
    grazing_loss: float = 0.5

    @classmethod
    def none(cls) -> DepthEffects:
        """An ideal sensor: exact depth rounded to whole units only."""
        return cls(noise=False, quantize=False, silhouettes=False, dropout=0.0, dark=False, grazing_loss=0.0)


def luminance(rgb: np.ndarray) -> np.ndarray:
    return np.asarray(rgb[..., 0] * 0.2126 + rgb[..., 1] * 0.7152 + rgb[..., 2] * 0.0722)


def flying_pixels(z: np.ndarray, jump_m: float, relative: float) -> np.ndarray:
    """Pixels whose 4-neighbour depth differs by more than the threshold (both sides of an edge)."""
    zf = np.where(np.isfinite(z), z, 0.0)
    thr = np.maximum(jump_m, relative * zf)
    out = np.zeros(z.shape, dtype=bool)
    dv = np.abs(np.diff(zf, axis=0))
    dh = np.abs(np.diff(zf, axis=1))
    ev = dv > np.minimum(thr[1:, :], thr[:-1, :])
    eh = dh > np.minimum(thr[:, 1:], thr[:, :-1])
    out[1:, :] |= ev
    out[:-1, :] |= ev
    out[:, 1:] |= eh
    out[:, :-1] |= eh
    return out


def apply_effects(
    z_m: np.ndarray,
    reflectance: np.ndarray,
    cos_incidence: np.ndarray,
    effects: DepthEffects,
    rng: np.random.Generator,
    unit_m: float = 0.001,
) -> np.ndarray:
    """True axial depth (metres, inf/NaN = no surface) → measured depth in metres, 0 where invalid."""
    z = np.where(np.isfinite(z_m), z_m, 0.0).astype(np.float64)
    valid = (z >= RANGE_M[0]) & (z <= RANGE_M[1])
    if effects.noise:
        sigma = effects.sigma_1m_mm * 1e-3 * (z / 1.0) ** 2
        z = z + rng.standard_normal(z.shape) * sigma
    if effects.silhouettes:
        valid &= ~flying_pixels(np.where(valid, z_m, 0.0), effects.edge_jump_m, effects.edge_relative)
    if effects.dark:
        p = effects.dark_max_loss * np.clip(1.0 - reflectance / effects.dark_reflectance, 0.0, 1.0)
        valid &= rng.random(z.shape) >= p
    if effects.grazing_loss > 0:
        grazing = np.abs(cos_incidence) < effects.grazing_cos
        valid &= ~(grazing & (rng.random(z.shape) < effects.grazing_loss))
    if effects.dropout > 0:
        valid &= rng.random(z.shape) >= effects.dropout
    if effects.quantize:
        z = np.rint(z / unit_m) * unit_m
    return np.where(valid, z, 0.0)


def to_units(depth_m: np.ndarray, unit_m: float = 0.001) -> np.ndarray:
    """Metres (0 = invalid) → the uint16 image as stored (whole depth units)."""
    return np.clip(np.rint(depth_m / unit_m), 0, 65535).astype(np.uint16)
