"""Render a world through a rig: a shaded colour photo, the depth image as the depth camera sees it, and
the same photo with ArUco stickers.

Shading is Lambertian with ambient light under one directional light from above (plus a faint
sheen and hard shadows), so faces of one object differ in brightness as in a real photo; edge pixels
of the photo are supersampled (anti-aliased). The ArUco image is noise-free and not anti-aliased. The depth image is cast from the depth camera's own
pose (T_base_camera · T_color_depth), intrinsics, resolution and distortion, then passed through the
sensor model of :mod:`plantorv.sim.sensor`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from pydantic import Field

from plantorv.errors import SimError
from plantorv.model.base import Frozen
from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform
from plantorv.sim import geometry as g
from plantorv.sim.antialias import antialias
from plantorv.sim.markers import DEFAULT_MARKER_SIDE_M, MarkerSpec, marker_specs, paint_markers
from plantorv.sim.raycast import Hits, camera_rays, cast, ground_hits, pixel_bounds
from plantorv.sim.sensor import DepthEffects, apply_effects, luminance, to_units
from plantorv.sim.shadows import shadowed
from plantorv.sim.world import World

LIGHT_DIR = np.array([0.25, 0.35, 1.0]) / np.linalg.norm([0.25, 0.35, 1.0])
AMBIENT, DIFFUSE, SPECULAR = 0.36, 0.68, 0.12


class RenderSettings(Frozen):
    seed: int = 0
    depth_effects: DepthEffects = DepthEffects()
    color_noise: float = Field(default=1.5, ge=0.0)  # σ of the colour sensor noise, 8-bit levels
    aruco: bool = True  # also render the ArUco image (noise-free)
    marker_side_m: float = Field(default=DEFAULT_MARKER_SIDE_M, gt=0.005, le=0.2)
    marker_supersample: int = Field(default=4, ge=1, le=8)
    robot_base: bool = True
    shadows: bool = True  # hard shadows of the light in the colour images
    antialias: bool = True  # supersample edge pixels of the photo (not the ArUco image)

    @classmethod
    def noiseless(cls, **kw: object) -> RenderSettings:
        return cls(depth_effects=DepthEffects.none(), color_noise=0.0, **kw)  # type: ignore[arg-type]


@dataclass
class RenderResult:
    rgb: np.ndarray  # (H, W, 3) uint8, RGB order, colour camera
    depth: np.ndarray  # (Hd, Wd) uint16 depth units, depth camera
    depth_m: np.ndarray  # (Hd, Wd) measured metres, 0 = invalid (before storage rounding)
    depth_true_m: np.ndarray  # (Hd, Wd) exact axial depth, inf where nothing was hit
    rgb_aruco: np.ndarray | None
    color_hits: Hits
    depth_hits: Hits
    markers: list[MarkerSpec]
    t_base_depth: Transform

    @property
    def color_depth_true_m(self) -> np.ndarray:
        """(H, W) exact axial depth as the *colour* camera sees it (inf = nothing): what a perfect
        depth-to-colour registration would produce."""
        return np.where(self.color_hits.owner == g.OWNER_NONE, np.inf, self.color_hits.t)

    def frame(self, rig: RGBDRig, name: str = "sim") -> RGBDFrame:
        """The colour + raw depth pair as an :class:`RGBDFrame`, as if loaded from the dataset files."""
        return RGBDFrame(rig=rig, rgb=self.rgb, depth=self.depth, name=name)


def table_albedo(px: np.ndarray, py: np.ndarray) -> np.ndarray:
    """Light oak with a soft grain along y, so the table has texture but no object colour."""
    px, py = np.asarray(px, np.float32), np.asarray(py, np.float32)
    # Irregular grain lines running along x, and a slow plank-to-plank tone change every 14 cm in y.
    phase = py * 140.0 + 1.8 * np.sin(px * 6.0 + py * 2.0) + 0.7 * np.sin(px * 17.0)
    grain = 0.035 * np.sin(phase) ** 8 - 0.02 + 0.03 * np.sin(np.floor(py / 0.14) * 2.4)
    return np.asarray(g.TABLE_ALBEDO, np.float32)[None, :] * (1.0 + grain)[:, None]


@lru_cache(maxsize=4)
def ground_albedo(cam: CameraIntrinsics, t_base_cam: Transform) -> np.ndarray:
    """(H, W, 3) albedo of the empty scene (textured table, floor), cached per camera pose."""
    t, owner, _ = ground_hits(cam, t_base_cam)
    r, o = t_base_cam.R, t_base_cam.t
    rays = camera_rays(cam)
    tt = np.where(owner == g.OWNER_TABLE, t, 0.0)  # whole-frame maths: cheaper than gathering table pixels
    px = o[0] + tt * (rays @ r[0])
    py = o[1] + tt * (rays @ r[1])
    tex = table_albedo(px.ravel(), py.ravel()).reshape(cam.height, cam.width, 3)
    albedo = np.where((owner == g.OWNER_TABLE)[..., None], np.nan_to_num(tex), np.float32(0.0)).astype(np.float32)
    albedo[owner == g.OWNER_FLOOR] = g.FLOOR_ALBEDO
    albedo.setflags(write=False)
    return albedo


def surface_albedo(hits: Hits, prims: g.Primitives, cam: CameraIntrinsics, t_base_cam: Transform) -> np.ndarray:
    """(H, W, 3) albedo of whatever each pixel sees."""
    albedo = ground_albedo(cam, t_base_cam).copy()
    things = (hits.owner >= 0) | (hits.owner == g.OWNER_ROBOT)
    albedo[things] = prims.owner_albedo(hits.owner[things])
    return albedo


def shadow_map(hits: Hits, prims: g.Primitives, cam: CameraIntrinsics, t_base_cam: Transform) -> np.ndarray:
    """(H, W) True where the light is blocked (only lit-facing table and object points are tested)."""
    out = np.zeros(hits.owner.shape, dtype=bool)
    lo, hi = prims.bounds()
    if lo is None or hi is None:
        return out
    # A shadow falls at most (height × horizontal/vertical slope of the light) beyond the primitives,
    # so only the image rectangle covering that region needs testing.
    reach = float(hi[2]) * float(np.hypot(LIGHT_DIR[0], LIGHT_DIR[1]) / LIGHT_DIR[2]) + 0.01
    x0, y0, x1, y1 = lo[0] - reach, lo[1] - reach, hi[0] + reach, hi[1] + reach
    region = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (0.0, float(hi[2]))])
    sl = pixel_bounds(region, cam, t_base_cam.inverse())
    if sl is None:
        return out
    pts = hits.points()[sl]
    owner = hits.owner[sl]
    normal = hits.normal[sl]
    with np.errstate(invalid="ignore"):
        test = (pts[..., 0] >= x0) & (pts[..., 0] <= x1) & (pts[..., 1] >= y0) & (pts[..., 1] <= y1)
    test &= (owner >= 0) | (owner == g.OWNER_TABLE)
    test &= normal @ LIGHT_DIR.astype(np.float32) > 0
    if test.any():
        sub = out[sl]
        sub[test] = shadowed(pts[test], normal[test].astype(np.float64), prims, LIGHT_DIR)
    return out


def shade(albedo: np.ndarray, hits: Hits, shadow: np.ndarray | None = None) -> np.ndarray:
    """Lambertian + ambient, plus a faint Blinn-Phong sheen so even black plastic shows its faces; in [0, 1]."""
    n = hits.normal
    lambert = np.clip(n @ LIGHT_DIR.astype(np.float32), 0.0, None)
    if shadow is not None:
        lambert = np.where(shadow, np.float32(0.0), lambert)
    light = np.where(hits.owner == g.OWNER_NONE, 0.0, AMBIENT + DIFFUSE * lambert).astype(np.float32)
    out = albedo * light[..., None]
    obj = hits.owner >= 0  # only objects are glossy, and they cover a small part of the image
    if shadow is not None:
        obj &= ~shadow
    view = -hits.dirs[obj]
    view /= np.linalg.norm(view, axis=-1, keepdims=True)
    half = view + LIGHT_DIR
    half /= np.linalg.norm(half, axis=-1, keepdims=True)
    sheen = SPECULAR * np.clip(np.einsum("nc,nc->n", n[obj], half), 0.0, 1.0) ** 24
    out[obj] += sheen[:, None].astype(np.float32)
    return np.clip(out, 0.0, 1.0)


def _shade_samples(hits: Hits, prims: g.Primitives, shadows: bool) -> np.ndarray:
    """Colours (N, 3) of a flat list of ray hits (the anti-aliasing sub-pixel samples)."""
    albedo = np.zeros(hits.owner.shape + (3,), dtype=np.float32)
    things = (hits.owner >= 0) | (hits.owner == g.OWNER_ROBOT)
    albedo[things] = prims.owner_albedo(hits.owner[things])
    table = hits.owner == g.OWNER_TABLE
    pts = hits.points()
    if table.any():
        albedo[table] = table_albedo(pts[table, 0], pts[table, 1])
    albedo[hits.owner == g.OWNER_FLOOR] = g.FLOOR_ALBEDO
    shadow = None
    if shadows:
        shadow = np.zeros(hits.owner.shape, dtype=bool)
        test = (things | table) & (hits.owner != g.OWNER_ROBOT) & (hits.normal @ LIGHT_DIR.astype(np.float32) > 0)
        if test.any():
            shadow[test] = shadowed(pts[test], hits.normal[test].astype(np.float64), prims, LIGHT_DIR)
    return shade(albedo, hits, shadow)


def _to_u8(img: np.ndarray, noise: float, rng: np.random.Generator | None) -> np.ndarray:
    v = img.astype(np.float32) * np.float32(255.0)
    if noise > 0 and rng is not None:
        v += rng.standard_normal(v.shape, dtype=np.float32) * np.float32(noise)
    return np.clip(np.rint(v), 0, 255).astype(np.uint8)


def render(world: World, rig: RGBDRig, settings: RenderSettings | None = None) -> RenderResult:
    """Render colour, depth and (optionally) ArUco images of ``world``."""
    settings = settings or RenderSettings()
    if rig.T_base_camera is None:
        raise SimError(f"rig {rig.name!r} has no T_base_camera; the simulator needs to know where the camera is")
    rng_color, rng_depth = (np.random.default_rng(s) for s in np.random.SeedSequence(settings.seed).spawn(2))
    prims = g.build_primitives(world, robot_base=settings.robot_base)

    t_base_color = rig.T_base_camera
    ch = cast(prims, rig.color, t_base_color)
    albedo = surface_albedo(ch, prims, rig.color, t_base_color)
    shadow = shadow_map(ch, prims, rig.color, t_base_color) if settings.shadows else None
    photo = shade(albedo, ch, shadow)
    if settings.antialias:
        photo = antialias(photo, ch, prims, rig.color, t_base_color, lambda h: _shade_samples(h, prims, settings.shadows), shadow)
    rgb = _to_u8(photo, settings.color_noise, rng_color)
    specs: list[MarkerSpec] = []
    rgb_aruco = None
    if settings.aruco:
        specs = marker_specs(world, settings.marker_side_m)
        marked = albedo.copy()
        paint_markers(marked, ch, rig.color, t_base_color, specs, settings.marker_supersample)
        rgb_aruco = _to_u8(shade(marked, ch, shadow), 0.0, None)

    t_base_depth = t_base_color @ rig.extrinsic
    dh = cast(prims, rig.depth_camera, t_base_depth)
    true_m = np.where(dh.owner == g.OWNER_NONE, np.inf, dh.t)
    refl = luminance(surface_albedo(dh, prims, rig.depth_camera, t_base_depth))
    with np.errstate(invalid="ignore", divide="ignore"):
        view = -dh.dirs / np.linalg.norm(dh.dirs, axis=-1, keepdims=True)
    cos_inc = np.nan_to_num(np.einsum("hwc,hwc->hw", dh.normal.astype(np.float64), view))
    depth_m = apply_effects(true_m, refl, cos_inc, settings.depth_effects, rng_depth, rig.depth_unit_m)
    return RenderResult(
        rgb=rgb,
        depth=to_units(depth_m, rig.depth_unit_m),
        depth_m=depth_m,
        depth_true_m=true_m,
        rgb_aruco=rgb_aruco,
        color_hits=ch,
        depth_hits=dh,
        markers=specs,
        t_base_depth=t_base_depth,
    )
