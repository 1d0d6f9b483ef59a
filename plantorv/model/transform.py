"""Rigid transforms named by frame: ``T_a_b`` maps points expressed in frame b into frame a.

So ``p_base = T_base_camera.apply(p_camera)`` and ``T_a_c = T_a_b @ T_b_c``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydantic import field_validator

from plantorv.model.base import Frozen, Mat3, Vec3

# A rotation read from a file may carry rounding; beyond this max |RᵀR − I| entry it is a mistake.
ORTHONORMAL_TOLERANCE = 1e-3
IDENTITY3: Mat3 = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


def orthonormality_error(rotation: np.ndarray) -> float:
    """Largest entry of |RᵀR − I|, plus |det R − 1|: 0 for a proper rotation."""
    r = np.asarray(rotation, dtype=float)
    return float(np.max(np.abs(r.T @ r - np.eye(3)))) + abs(float(np.linalg.det(r)) - 1.0)


def nearest_rotation(rotation: np.ndarray) -> np.ndarray:
    """The proper rotation closest to ``rotation`` in the Frobenius norm (polar decomposition via SVD)."""
    u, _, vt = np.linalg.svd(np.asarray(rotation, dtype=float))
    d = np.sign(np.linalg.det(u @ vt))
    return np.asarray(u @ np.diag([1.0, 1.0, d]) @ vt)


class Transform(Frozen):
    """A rigid transform: ``p_to = rotation @ p_from + translation_m``.

    ``rotation`` is 3×3, given by rows; it is re-orthonormalised when within
    :data:`ORTHONORMAL_TOLERANCE` and rejected beyond it.
    """

    rotation: Mat3 = IDENTITY3
    translation_m: Vec3 = (0.0, 0.0, 0.0)

    @field_validator("rotation", mode="before")
    @classmethod
    def _proper_rotation(cls, value: Any) -> Any:
        r = np.asarray(value, dtype=float)
        if r.shape != (3, 3):
            raise ValueError(f"rotation must be 3x3 rows, got shape {r.shape}")
        if not np.all(np.isfinite(r)):
            raise ValueError("rotation has non-finite entries")
        err = orthonormality_error(r)
        if err > ORTHONORMAL_TOLERANCE:
            raise ValueError(
                f"rotation is not orthonormal (max |R^T R - I| + |det R - 1| = {err:.4g} > "
                f"{ORTHONORMAL_TOLERANCE}); fix the calibration"
            )
        if err > 1e-12:
            r = nearest_rotation(r)
        return tuple(tuple(float(x) for x in row) for row in r)

    @field_validator("translation_m", mode="after")
    @classmethod
    def _finite(cls, value: Vec3) -> Vec3:
        if not all(math.isfinite(x) for x in value):
            raise ValueError("translation has non-finite entries")
        return value

    @classmethod
    def identity(cls) -> Transform:
        return cls()

    @classmethod
    def from_matrix(cls, matrix: np.ndarray) -> Transform:
        m = np.asarray(matrix, dtype=float)
        if m.shape != (4, 4):
            raise ValueError(f"expected a 4x4 matrix, got {m.shape}")
        return cls(rotation=m[:3, :3].tolist(), translation_m=tuple(m[:3, 3].tolist()))  # type: ignore[arg-type]

    @classmethod
    def from_rt(cls, rotation: np.ndarray, translation: np.ndarray) -> Transform:
        return cls(rotation=np.asarray(rotation).tolist(), translation_m=tuple(np.asarray(translation, dtype=float).reshape(3).tolist()))  # type: ignore[arg-type]

    @property
    def R(self) -> np.ndarray:  # noqa: N802 - maths notation
        return np.array(self.rotation, dtype=float)

    @property
    def t(self) -> np.ndarray:
        return np.array(self.translation_m, dtype=float)

    def matrix(self) -> np.ndarray:
        """4×4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.R
        m[:3, 3] = self.t
        return m

    def inverse(self) -> Transform:
        r = self.R
        return Transform.from_rt(r.T, -r.T @ self.t)

    def __matmul__(self, other: Transform) -> Transform:
        return Transform.from_rt(self.R @ other.R, self.R @ other.t + self.t)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform points of shape (3,) or (N, 3)."""
        p = np.asarray(points, dtype=float)
        return p @ self.R.T + self.t
