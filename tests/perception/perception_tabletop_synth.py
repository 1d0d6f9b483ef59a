"""Real-world tabletop frames for tests, made small and exact: a finite table with the floor below and
behind it, a wall, furniture, things on the table, things hanging over it, printed packaging, and a
stereo-like sensor (smoothed depth, fattened edges, noise).

Independent of ``plantorv.sim`` (whose table is endless and whose blocks are flat-coloured): every
primitive is a box in the world frame (z up, the table's top at z = 0), ray-cast exactly; objects have
instance ids ≥ 1, the scenery (table, floor, wall, furniture) id 0.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from tests.perception.perception_core_synth import box_hits, look_at, world_rays

Texture = Callable[[np.ndarray], np.ndarray]  # (N, 3) local hit points → (N, 3) albedo


@dataclass(frozen=True)
class Box:
    centre: tuple[float, float, float]  # of its bottom face
    size: tuple[float, float, float]
    rgb: tuple[float, float, float]
    yaw: float = 0.0
    instance: int = 0  # ≥ 1: an object the pipeline should find; 0: scenery
    texture: Texture | None = field(default=None, compare=False)


def table(length: float = 0.9, width: float = 0.7, rgb: tuple[float, float, float] = (0.55, 0.40, 0.28)) -> list[Box]:
    """A table top (its top at z = 0, centred at x = 0.35) with the floor 0.75 m below it."""
    return [Box((0.35, 0.0, -0.03), (length, width, 0.03), rgb),
            Box((0.35, 0.0, -0.80), (8.0, 8.0, 0.05), (0.35, 0.36, 0.38))]


def printed(seed: int, base: tuple[float, float, float], cell_m: float = 0.012) -> Texture:
    """Packaging print: random coloured patches and lines on ``base``, fixed to the box's surface."""
    rng = np.random.default_rng(seed)
    colours = rng.uniform(0.05, 0.95, size=(64, 3))

    def tex(p: np.ndarray) -> np.ndarray:
        cell = np.floor(p / cell_m).astype(np.int64)
        key = (cell[:, 0] * 73856093 ^ cell[:, 1] * 19349663 ^ cell[:, 2] * 83492791) & 63
        out = np.tile(np.asarray(base, float), (p.shape[0], 1))
        inked = (key % 3) != 0
        out[inked] = colours[key[inked]]
        return out

    return tex


def rig_vga(elevation_deg: float = 45.0, distance_m: float = 0.85, with_base: bool = True) -> RGBDRig:
    color = CameraIntrinsics(width=640, height=480, fx=600.0, fy=600.0, cx=319.5, cy=239.5)
    el = math.radians(elevation_deg)
    target = np.array([0.35, 0.0, 0.0])
    eye = target + distance_m * np.array([-math.cos(el), 0.0, math.sin(el)])
    t = look_at(eye, target)
    return RGBDRig(name="tabletop-test", color=color, T_base_camera=t if with_base else None)


def render(boxes: list[Box], rig: RGBDRig, *, smear_px: int = 0, noise_mm: float = 0.0, seed: int = 0
           ) -> tuple[RGBDFrame, np.ndarray]:
    """The frame (colour + registered uint16 mm depth) and the instance ids per pixel. ``smear_px``:
    the depth is box-filtered over that radius (a stereo sensor's smoothing: jumps spread, foreground
    fattens); ``noise_mm``: Gaussian depth noise at 1 m, growing with z²."""
    cam = rig.color
    o, d = world_rays(rig)
    n = d.shape[0]
    t_best = np.full(n, np.inf)
    owner = np.full(n, -1)
    normal = np.zeros((n, 3))
    local = np.zeros((n, 3))
    for k, b in enumerate(boxes):
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        r = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        lo_o = r.T @ (o - np.asarray(b.centre, float))
        ld = d @ r
        hx, hy, hz = b.size[0] / 2, b.size[1] / 2, b.size[2]
        lo, hi = np.array([-hx, -hy, 0.0]), np.array([hx, hy, hz])
        upd, tmin, nl = box_hits(lo, hi, lo_o, ld, t_best)
        t_best[upd] = tmin[upd]
        owner[upd] = k
        normal[upd] = nl @ r.T
        local[upd] = lo_o + tmin[upd, None] * ld[upd]
    shade = 0.35 + 0.65 * np.clip(normal @ (np.array([0.3, -0.4, 1.0]) / np.linalg.norm([0.3, -0.4, 1.0])), 0, 1)
    albedo = np.full((n, 3), 0.2)
    inst = np.zeros(n, dtype=np.int32)
    for k, b in enumerate(boxes):
        sel = owner == k
        albedo[sel] = b.texture(local[sel]) if b.texture is not None else b.rgb
        inst[sel] = b.instance
    lin = np.clip(albedo * shade[:, None], 0, 1)
    srgb = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    rgb = (srgb * 255 + 0.5).astype(np.uint8).reshape(cam.height, cam.width, 3)
    z = np.where(np.isfinite(t_best), t_best, 0.0).reshape(cam.height, cam.width)
    if smear_px > 0:
        k = 2 * smear_px + 1
        valid = (z > 0).astype(np.float32)
        z = (cv2.boxFilter(z.astype(np.float32), -1, (k, k), normalize=False)
             / np.maximum(cv2.boxFilter(valid, -1, (k, k), normalize=False), 1.0)) * (z > 0)
    if noise_mm > 0:
        rng = np.random.default_rng(seed)
        z = z + rng.standard_normal(z.shape) * noise_mm * 1e-3 * z * z
    depth = np.clip(np.rint(z * 1000.0), 0, 65535).astype(np.uint16)
    return RGBDFrame(rig=rig, rgb=rgb, depth=depth, name="tabletop"), inst.reshape(cam.height, cam.width)
