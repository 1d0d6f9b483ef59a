"""A small, independent ray-caster for perception-core tests: boxes, trays and cylinders on a table.

Independent of ``plantorv.sim`` on purpose: the tests then check the pipeline against geometry computed
a second way. Renders a registered (depth = colour size) frame with Lambertian shading and exact depth,
plus per-pixel instance ids and the projected top-face centre of every object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from plantorv.model.camera import CameraIntrinsics
from plantorv.model.frame import RGBDFrame
from plantorv.model.rig import RGBDRig
from plantorv.model.transform import Transform

PALETTE = {
    "red": (0.80, 0.10, 0.10),
    "orange": (0.95, 0.45, 0.05),
    "yellow": (0.92, 0.82, 0.10),
    "green": (0.12, 0.60, 0.18),
    "blue": (0.10, 0.25, 0.80),
    "purple": (0.50, 0.15, 0.65),
    "white": (0.92, 0.92, 0.90),
    "black": (0.04, 0.04, 0.045),
    "grey": (0.50, 0.50, 0.52),
}
TABLE_RGB = (0.55, 0.50, 0.42)
WALL = 0.005


@dataclass(frozen=True)
class Obj:
    name: str
    kind: str  # block | tray | cylinder
    color: str
    x: float
    y: float
    size: tuple[float, float, float]
    z: float = 0.0
    yaw: float = 0.0

    @property
    def top_center(self) -> np.ndarray:
        top = self.z + (WALL if self.kind == "tray" else self.size[2])
        return np.array([self.x, self.y, top])


def look_at(eye: np.ndarray, target: np.ndarray) -> Transform:
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return Transform.from_rt(np.stack([x, y, z], axis=1), eye)


def small_rig(width: int = 480, height: int = 270, elevation_deg: float = 50.0) -> RGBDRig:
    s = width / 1920
    color = CameraIntrinsics(width=width, height=height, fx=1120.0 * s, fy=1120.0 * s, cx=width / 2 - 0.5,
                             cy=height / 2 - 0.5)
    el, az = math.radians(elevation_deg), math.radians(12.0)
    target = np.array([0.30, 0.0, 0.0])
    eye = target + 0.9 * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    return RGBDRig(name="test", color=color, T_base_camera=look_at(eye, target))


def _boxes(o: Obj) -> list[tuple[np.ndarray, np.ndarray]]:
    """Local-frame (lo, hi) boxes making up the object (a tray: floor + 4 walls)."""
    hx, hy, h = o.size[0] / 2, o.size[1] / 2, o.size[2]
    if o.kind != "tray":
        return [(np.array([-hx, -hy, 0.0]), np.array([hx, hy, h]))]
    w = WALL
    return [
        (np.array([-hx, -hy, 0.0]), np.array([hx, hy, w])),
        (np.array([-hx, -hy, 0.0]), np.array([-hx + w, hy, h])),
        (np.array([hx - w, -hy, 0.0]), np.array([hx, hy, h])),
        (np.array([-hx, -hy, 0.0]), np.array([hx, -hy + w, h])),
        (np.array([-hx, hy - w, 0.0]), np.array([hx, hy, h])),
    ]


def world_rays(rig: RGBDRig) -> tuple[np.ndarray, np.ndarray]:
    """(camera centre, (H·W, 3) ray directions with axial length 1) in the base frame, row-major pixels."""
    cam, tbc = rig.color, rig.T_base_camera
    assert tbc is not None
    v, u = np.mgrid[0 : cam.height, 0 : cam.width].astype(float)
    d_cam = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], axis=-1).reshape(-1, 3)
    return np.asarray(tbc.t, float), d_cam @ tbc.R.T


def box_hits(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, rays: np.ndarray, t_best: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slab test of rays (local frame: ``origin`` + t·``rays``) against the box [lo, hi]: (the rays it is
    the nearest hit of so far, each ray's entry t, the local normals of those hits)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - origin) / rays
        t2 = (hi - origin) / rays
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    axis = np.nanargmax(np.minimum(t1, t2), axis=1)
    upd = (tmax >= tmin) & (tmin > 0) & (tmin < t_best)
    nl = np.zeros((int(upd.sum()), 3))
    nl[np.arange(nl.shape[0]), axis[upd]] = -np.sign(rays[upd, axis[upd]])
    return upd, tmin, nl


def render(objects: list[Obj], rig: RGBDRig, light: tuple[float, float, float] = (0.3, -0.4, 1.0)) -> dict[str, np.ndarray]:
    cam = rig.color
    tbc = rig.T_base_camera
    assert tbc is not None
    o, d = world_rays(rig)
    n_rays = d.shape[0]
    t_best = np.full(n_rays, np.inf)
    inst = np.full(n_rays, -1)
    normal = np.zeros((n_rays, 3))
    with np.errstate(divide="ignore", invalid="ignore"):
        t_table = -o[2] / d[:, 2]
    hit = t_table > 0
    t_best[hit] = t_table[hit]
    normal[hit] = [0, 0, 1]
    for k, ob in enumerate(objects):
        c, s = math.cos(ob.yaw), math.sin(ob.yaw)
        r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        lo_o = r.T @ (o - np.array([ob.x, ob.y, ob.z]))
        ld = d @ r  # = (r.T @ d.T).T
        if ob.kind == "cylinder":
            rad, h = ob.size[0] / 2, ob.size[2]
            a = ld[:, 0] ** 2 + ld[:, 1] ** 2
            b = 2 * (lo_o[0] * ld[:, 0] + lo_o[1] * ld[:, 1])
            cc = lo_o[0] ** 2 + lo_o[1] ** 2 - rad**2
            disc = b * b - 4 * a * cc
            with np.errstate(invalid="ignore", divide="ignore"):
                ts = (-b - np.sqrt(disc)) / (2 * a)
                zs = lo_o[2] + ts * ld[:, 2]
                side = (disc > 0) & (ts > 0) & (zs >= 0) & (zs <= h)
                tt = (h - lo_o[2]) / ld[:, 2]
                px, py = lo_o[0] + tt * ld[:, 0], lo_o[1] + tt * ld[:, 1]
                top = (tt > 0) & (px**2 + py**2 <= rad**2)
            for mask, tv, kind in ((side, ts, "side"), (top, tt, "top")):
                upd = mask & (tv < t_best)
                t_best[upd] = tv[upd]
                inst[upd] = k
                if kind == "top":
                    normal[upd] = [0, 0, 1]
                else:
                    p = lo_o + tv[upd, None] * ld[upd]
                    nl = np.stack([p[:, 0], p[:, 1], np.zeros(len(p))], axis=-1) / rad
                    normal[upd] = nl @ r.T
            continue
        for lo, hi in _boxes(ob):
            upd, tmin, nl = box_hits(lo, hi, lo_o, ld, t_best)
            t_best[upd] = tmin[upd]
            inst[upd] = k
            normal[upd] = nl @ r.T
    lt = np.asarray(light) / np.linalg.norm(light)
    shade = 0.35 + 0.65 * np.clip(normal @ lt, 0, 1)
    albedo = np.tile(np.array(TABLE_RGB), (n_rays, 1))
    for k, ob in enumerate(objects):
        albedo[inst == k] = PALETTE[ob.color]
    lin = np.clip(albedo * shade[:, None], 0, 1)
    srgb = np.where(lin <= 0.0031308, 12.92 * lin, 1.055 * lin ** (1 / 2.4) - 0.055)
    rgb = (srgb * 255 + 0.5).astype(np.uint8).reshape(cam.height, cam.width, 3)
    z_axial = np.where(np.isfinite(t_best), t_best, 0.0)  # d_cam has z = 1, so t is axial depth
    depth = z_axial.reshape(cam.height, cam.width)
    tops = []
    for ob in objects:
        pc = tbc.inverse().apply(ob.top_center)
        px = cam.project(pc[None])[0]
        tops.append((px, pc[2]))
    return {"rgb": rgb, "depth_m": depth, "inst": inst.reshape(cam.height, cam.width), "tops": tops}  # type: ignore[dict-item]


def frame_of(objects: list[Obj], rig: RGBDRig | None = None) -> tuple[RGBDFrame, dict[str, np.ndarray]]:
    rig = rig or small_rig()
    out = render(objects, rig)
    depth_mm = np.clip(np.rint(out["depth_m"] * 1000), 0, 65535).astype(np.uint16)
    return RGBDFrame(rig=rig, rgb=out["rgb"], depth=depth_mm, name="synth"), out


def demo_objects() -> list[Obj]:
    """Two trays, a block in one of them, a two-block stack, a cylinder and loose blocks."""
    return [
        Obj("Blue tray", "tray", "blue", 0.22, -0.14, (0.16, 0.12, 0.04)),
        Obj("Red tray", "tray", "red", 0.24, 0.13, (0.16, 0.12, 0.04)),
        Obj("Green block", "block", "green", 0.24, 0.13, (0.04, 0.04, 0.04), z=WALL),
        Obj("Yellow block", "block", "yellow", 0.38, 0.02, (0.05, 0.05, 0.05)),
        Obj("Purple block", "block", "purple", 0.38, 0.02, (0.035, 0.035, 0.035), z=0.05, yaw=0.4),
        Obj("Orange cylinder", "cylinder", "orange", 0.40, -0.15, (0.05, 0.05, 0.08)),
        Obj("White block", "block", "white", 0.12, 0.02, (0.04, 0.04, 0.04), yaw=0.3),
    ]
