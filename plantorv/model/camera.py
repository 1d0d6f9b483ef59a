"""Pinhole camera intrinsics with OpenCV distortion models, and the projection maths on them.

Distortion coefficients are stored in OpenCV order ``k1, k2, p1, p2, k3, k4, k5, k6``:
``plumb_bob`` uses the first five, ``rational_polynomial`` all eight. Pixel coordinates follow OpenCV:
the centre of the top-left pixel is (0, 0), u to the right, v down; camera z looks forward.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import field_validator, model_validator

from plantorv.model.base import Frozen

DistortionModel = Literal["none", "plumb_bob", "rational_polynomial"]
_N_COEFFS = {"none": 0, "plumb_bob": 5, "rational_polynomial": 8}


class CameraIntrinsics(Frozen):
    """Image size in pixels, focal lengths and principal point in pixels, lens distortion."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion_model: DistortionModel = "none"
    distortion: tuple[float, ...] = ()

    @field_validator("width", "height")
    @classmethod
    def _positive_size(cls, v: int) -> int:
        if v <= 0:
            raise ValueError(f"must be a positive number of pixels, got {v}")
        return v

    @field_validator("fx", "fy")
    @classmethod
    def _positive_focal(cls, v: float) -> float:
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"focal length must be positive and finite, got {v}")
        return v

    @field_validator("cx", "cy")
    @classmethod
    def _finite(cls, v: float) -> float:
        if not math.isfinite(v):
            raise ValueError("principal point must be finite")
        return v

    @model_validator(mode="after")
    def _coefficients_fit_model(self) -> CameraIntrinsics:
        if not (0.0 <= self.cx <= self.width and 0.0 <= self.cy <= self.height):
            # Intrinsics of another resolution (a 1920-wide calibration on a 640-wide image) put it outside.
            raise ValueError(
                f"principal point ({self.cx:g}, {self.cy:g}) lies outside the {self.width}x{self.height} image; "
                "the intrinsics are for another resolution: scale fx, fy, cx, cy with the image"
            )
        n = _N_COEFFS[self.distortion_model]
        if len(self.distortion) > 8 or (self.distortion_model == "none" and any(self.distortion)):
            raise ValueError(
                f"distortion has {len(self.distortion)} coefficients, which does not fit model "
                f"{self.distortion_model!r} (expects {n})"
            )
        if not all(math.isfinite(x) for x in self.distortion):
            raise ValueError("distortion coefficients must be finite")
        if self.distortion_model == "plumb_bob" and any(self.distortion[5:]):
            raise ValueError("plumb_bob takes 5 coefficients (k1 k2 p1 p2 k3); use rational_polynomial for 8")
        if self.distortion_model != "none" and len(self.distortion) not in (0, 4, 5, 8):
            # OpenCV reads 4, 5 or 8 coefficients; any other count is a truncated or mislabelled calibration.
            raise ValueError(
                f"distortion has {len(self.distortion)} coefficients; give 4, 5 or 8 "
                "(k1 k2 p1 p2 [k3 [k4 k5 k6]]) as OpenCV does"
            )
        return self

    # -- matrices -----------------------------------------------------------------------------------
    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return (self.width, self.height)

    def K(self) -> np.ndarray:  # noqa: N802 - maths notation
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def coeffs8(self) -> np.ndarray:
        """Distortion coefficients padded to 8, OpenCV order."""
        c = np.zeros(8)
        c[: len(self.distortion)] = self.distortion
        return c

    def dist_coeffs(self) -> np.ndarray:
        """Coefficients as OpenCV functions expect them (5 for plumb_bob, 8 for rational)."""
        n = _N_COEFFS[self.distortion_model]
        return self.coeffs8()[: max(n, 4)] if n else np.zeros(5)

    @property
    def has_distortion(self) -> bool:
        return self.distortion_model != "none" and any(abs(x) > 0 for x in self.distortion)

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same lens at another resolution of the same aspect (pixel-centre convention)."""
        sx, sy = width / self.width, height / self.height
        return self.model_copy(
            update={
                "width": width,
                "height": height,
                "fx": self.fx * sx,
                "fy": self.fy * sy,
                "cx": (self.cx + 0.5) * sx - 0.5,
                "cy": (self.cy + 0.5) * sy - 0.5,
            }
        )

    # -- distortion on normalised coordinates --------------------------------------------------------
    def distort(self, xy: np.ndarray) -> np.ndarray:
        """Ideal normalised coordinates (N, 2) → distorted normalised coordinates (N, 2)."""
        xy = np.asarray(xy, dtype=np.float64)
        if not self.has_distortion:
            return xy.copy()
        k1, k2, p1, p2, k3, k4, k5, k6 = self.coeffs8()
        x, y = xy[..., 0], xy[..., 1]
        r2 = x * x + y * y
        radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
        yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
        return np.stack([xd, yd], axis=-1)

    def undistort(self, xy_d: np.ndarray, iterations: int = 30, tol: float = 1e-10) -> np.ndarray:
        """Distorted normalised coordinates → ideal ones, by fixed-point iteration run to convergence.

        Points that do not converge (outside the lens model's valid field) come back as NaN instead of
        a silently wrong value, unlike a fixed iteration count.
        """
        xy_d = np.asarray(xy_d, dtype=np.float64)
        if not self.has_distortion:
            return xy_d.copy()
        k1, k2, p1, p2, k3, k4, k5, k6 = self.coeffs8()
        xd, yd = xy_d[..., 0], xy_d[..., 1]
        x, y = xd.copy(), yd.copy()
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
            dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            dy = p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            with np.errstate(divide="ignore", invalid="ignore"):
                x_new = (xd - dx) / radial
                y_new = (yd - dy) / radial
            step = np.maximum(np.abs(x_new - x), np.abs(y_new - y))
            x, y = x_new, y_new
            if np.all(~(step > tol)):
                break
        out = np.stack([x, y], axis=-1)
        residual = np.max(np.abs(self.distort(out) - xy_d), axis=-1)
        out[~(residual < 1e-6)] = np.nan
        return out

    # -- projection ---------------------------------------------------------------------------------
    def project(self, points: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) in metres → pixels (N, 2). Points with z ≤ 0 give NaN."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        z = p[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = p[:, :2] / z[:, None]
        xy[~(z > 1e-9)] = np.nan
        d = self.distort(xy)
        return np.stack([self.fx * d[:, 0] + self.cx, self.fy * d[:, 1] + self.cy], axis=-1)

    def pixel_to_normalized(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) → ideal normalised coordinates (N, 2) (rays with z = 1)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        xy_d = np.stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy], axis=-1)
        return self.undistort(xy_d)

    def deproject(self, uv: np.ndarray, depth_m: np.ndarray | float) -> np.ndarray:
        """Pixels (N, 2) and axial depth (N,) in metres → camera-frame points (N, 3)."""
        xy = self.pixel_to_normalized(uv)
        z = np.broadcast_to(np.asarray(depth_m, dtype=np.float64), (xy.shape[0],))
        return np.stack([xy[:, 0] * z, xy[:, 1] * z, z], axis=-1)

    def pixel_grid(self) -> np.ndarray:
        """All pixel centres as (H*W, 2) (u, v), row-major."""
        v, u = np.mgrid[0 : self.height, 0 : self.width]
        return np.stack([u.ravel(), v.ravel()], axis=-1).astype(np.float64)
